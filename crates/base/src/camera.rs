//! The camera noise that shadowless assumes where none is measured: the paper's IR camera
//! (Basler acA720-520um). The simulated rig's camera draws its noise with it, and the touch
//! detector's noise model starts from it until `touch::NoiseModel::fit` measures a real one.

/// Photo-electrons per digital number (shot noise: variance = signal / this, in DN^2).
pub const SIM_ELECTRONS_PER_DN: f64 = 10.0;

/// Read noise (DN, standard deviation).
pub const SIM_READ_NOISE_DN: f64 = 1.0;

/// A simulated camera's sensor given as `ELECTRONS_PER_DN,READ_NOISE_DN` (the apps'
/// `--sim-ir-noise`): a positive gain and a read noise of 0 or more. The error says what to give.
///
/// ```
/// assert_eq!(base::camera::parse_sensor("2.5, 3"), Ok((2.5, 3.0)));
/// assert!(base::camera::parse_sensor("nan,1").is_err() && base::camera::parse_sensor("10").is_err());
/// ```
pub fn parse_sensor(s: &str) -> Result<(f64, f64), String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [e, r] = parts.as_slice() else {
        return Err(format!("{s:?}: give two numbers, ELECTRONS_PER_DN,READ_NOISE_DN (the paper's camera: 10,1)"));
    };
    match (e.parse::<f64>(), r.parse::<f64>()) {
        (Ok(e), Ok(r)) if e.is_finite() && e > 0.0 && r.is_finite() && r >= 0.0 => Ok((e, r)),
        _ => Err(format!(
            "{s:?}: electrons per DN must be a positive number and the read noise (DN) one of 0 or more (the paper's camera: 10,1)"
        )),
    }
}
