//! The camera noise that shadowless assumes where none is measured: the paper's IR camera
//! (Basler acA720-520um). The simulated rig's camera draws its noise with it, and the touch
//! detector's noise model starts from it until `touch::NoiseModel::fit` measures a real one.

/// Photo-electrons per digital number (shot noise: variance = signal / this, in DN^2).
pub const SIM_ELECTRONS_PER_DN: f64 = 10.0;

/// Read noise (DN, standard deviation).
pub const SIM_READ_NOISE_DN: f64 = 1.0;
