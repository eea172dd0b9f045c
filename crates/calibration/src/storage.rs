//! `calibration.yaml`: OpenCV FileStorage, so that OpenCV in any language reads it. The nodes
//! are those of the common capture layout's tools (`camera_matrix`, `camera_distortion`,
//! `projector_matrix`, `projector_distortion`, `rotation`, `translation` (projector from camera,
//! mm), `image_size`, `projector_size`, `rms`), and, once the proxy has been aligned, where the
//! camera stands in the plate frame (`camera_to_plate_rotation`, `camera_position_mm`) and the
//! rig it belongs to (`rig`). Written whole or not at all ([`base::write_atomic`]).

use std::path::Path;

use geometry::{Distortion, Lens, Pinhole};
use glam::{DMat3, DVec3};
use opencv::core::{FileStorage, FileStorage_Mode, Mat};
use opencv::prelude::*;

use crate::error::cv;
use crate::{CalibrationError, Intrinsics, Result, Stereo};

/// What a calibration file holds.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Calibration {
    /// The pair's intrinsics and stereo pose.
    pub stereo: Stereo,
    /// The camera's pose in the plate frame (camera-to-plate rotation, row-major; position,
    /// mm), when the proxy was aligned.
    pub camera_in_plate: Option<([[f64; 3]; 3], [f64; 3])>,
    /// The rig's name, when known.
    pub rig: Option<String>,
}

fn mat3(m: &[[f64; 3]; 3]) -> DMat3 {
    DMat3::from_cols_array_2d(m).transpose()
}
fn rows(m: DMat3) -> [[f64; 3]; 3] {
    m.transpose().to_cols_array_2d()
}

/// A lens in the plate frame from OpenCV intrinsics and the plate-to-lens extrinsics
/// (`x_lens = R x_plate + t`). OpenCV puts pixel `i`'s centre at `i`, shadowless at `i + 0.5`.
pub fn lens_of(i: &Intrinsics, r: DMat3, t: DVec3) -> Lens {
    let k = i.matrix;
    Lens {
        pinhole: Pinhole {
            width: i.size[0],
            height: i.size[1],
            fx: k[0][0],
            fy: k[1][1],
            cx: k[0][2] + 0.5,
            cy: k[1][2] + 0.5,
            position: -(r.transpose() * t),
            rotation: r.transpose(),
        },
        distortion: Distortion::from_array(i.distortion),
    }
}

impl Calibration {
    /// A calibration from poses known otherwise (measured, or a design's): `projector` and
    /// `camera` as pinholes in the plate frame, no distortion, every fit's figure 0 and each
    /// standard deviation unknown (NaN). For a rig built to a CAD model, and for tests that need
    /// the exact design.
    pub fn of_poses(projector: &Pinhole, camera: &Pinhole, rig: Option<&str>) -> Calibration {
        let k = |q: &Pinhole| Intrinsics {
            size: [q.width, q.height],
            matrix: [[q.fx, 0.0, q.cx - 0.5], [0.0, q.fy, q.cy - 0.5], [0.0, 0.0, 1.0]],
            distortion: [0.0; 5],
        };
        // Camera to projector: x_p = R x_c + t.
        let r = projector.rotation.transpose() * camera.rotation;
        let t = projector.rotation.transpose() * (camera.position - projector.position);
        let stereo = Stereo {
            camera: k(camera),
            camera_alone: k(camera),
            projector: k(projector),
            rotation: rows(r),
            translation: t.to_array(),
            rms: 0.0,
            camera_rms: 0.0,
            projector_rms: 0.0,
            per_pose_rms: Vec::new(),
            camera_std: [f64::NAN; 4],
            projector_std: [f64::NAN; 4],
        };
        let mut cal = Calibration { stereo, camera_in_plate: None, rig: rig.map(str::to_owned) };
        cal.set_camera_pose(camera.rotation, camera.position);
        cal
    }

    /// The calibration at `path`, refused unless it was made for the rig named `rig` (a file
    /// that names no rig is taken) and holds the projector's pose in the plate frame (what
    /// rendering and compensation need); with that projector's lens.
    pub fn load_for_rig(path: &Path, rig: &str) -> Result<(Calibration, Lens)> {
        let cal = Calibration::load(path)?;
        if let Some(name) = &cal.rig
            && name != rig
        {
            return Err(CalibrationError::Mismatch {
                path: path.to_path_buf(),
                reason: format!("it was made for rig `{name}`, not `{rig}`"),
                fix: "calibrate this rig (`shadowless calibrate --rig ...`) or pass its own calibration.yaml".into(),
            });
        }
        let lens = cal.projector_lens().ok_or_else(|| CalibrationError::Mismatch {
            path: path.to_path_buf(),
            reason: "the projector has no pose in the plate frame (the proxy was not aligned)".into(),
            fix: "rerun `shadowless calibrate` on the rig, so that the proxy is aligned".into(),
        })?;
        Ok((cal, lens))
    }

    /// The camera in the plate frame, when the proxy was aligned.
    pub fn camera_lens(&self) -> Option<Lens> {
        let (r, p) = self.camera_in_plate?;
        let r = mat3(&r);
        let p = DVec3::from_array(p);
        Some(lens_of(&self.stereo.camera, r.transpose(), -(r.transpose() * p)))
    }

    /// The projector in the plate frame, when the proxy was aligned.
    pub fn projector_lens(&self) -> Option<Lens> {
        let (rc, pc) = self.camera_in_plate?;
        let (rc, pc) = (mat3(&rc), DVec3::from_array(pc));
        let r = mat3(&self.stereo.rotation);
        let t = DVec3::from_array(self.stereo.translation);
        // x_p = R x_c + t and x_c = Rc^T (x - pc)  =>  x_p = R Rc^T x + (t - R Rc^T pc).
        let rp = r * rc.transpose();
        Some(lens_of(&self.stereo.projector, rp, t - rp * pc))
    }

    /// Set the camera's pose in the plate frame from its lens.
    pub fn set_camera_pose(&mut self, rotation: DMat3, position: DVec3) {
        self.camera_in_plate = Some((rows(rotation), position.to_array()));
    }

    /// Write `path` (YAML FileStorage) atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut fs =
            FileStorage::new("calibration.yaml", FileStorage_Mode::WRITE as i32 | FileStorage_Mode::MEMORY as i32, "")
                .map_err(cv("FileStorage"))?;
        let s = &self.stereo;
        let m3 = |m: &[[f64; 3]; 3]| Mat::from_slice_2d(m).map_err(cv("matrix"));
        let row = |v: &[f64]| Mat::from_slice_2d(&[v]).map_err(cv("matrix"));
        let w = &mut fs;
        opencv::core::write_mat(w, "camera_matrix", &m3(&s.camera.matrix)?).map_err(cv("write"))?;
        opencv::core::write_mat(w, "camera_distortion", &row(&s.camera.distortion)?).map_err(cv("write"))?;
        opencv::core::write_mat(w, "projector_matrix", &m3(&s.projector.matrix)?).map_err(cv("write"))?;
        opencv::core::write_mat(w, "projector_distortion", &row(&s.projector.distortion)?).map_err(cv("write"))?;
        opencv::core::write_mat(w, "rotation", &m3(&s.rotation)?).map_err(cv("write"))?;
        opencv::core::write_mat(
            w,
            "translation",
            &Mat::from_slice_2d(&[[s.translation[0]], [s.translation[1]], [s.translation[2]]]).map_err(cv("matrix"))?,
        )
        .map_err(cv("write"))?;
        let size = |v: [usize; 2]| Mat::from_slice_2d(&[[v[0] as i32, v[1] as i32]]).map_err(cv("matrix"));
        opencv::core::write_mat(w, "image_size", &size(s.camera.size)?).map_err(cv("write"))?;
        opencv::core::write_mat(w, "projector_size", &size(s.projector.size)?).map_err(cv("write"))?;
        opencv::core::write_f64(w, "rms", s.rms).map_err(cv("write"))?;
        opencv::core::write_f64(w, "camera_rms", s.camera_rms).map_err(cv("write"))?;
        opencv::core::write_f64(w, "projector_rms", s.projector_rms).map_err(cv("write"))?;
        if let Some((r, p)) = &self.camera_in_plate {
            opencv::core::write_mat(w, "camera_to_plate_rotation", &m3(r)?).map_err(cv("write"))?;
            opencv::core::write_mat(
                w,
                "camera_position_mm",
                &Mat::from_slice_2d(&[[p[0]], [p[1]], [p[2]]]).map_err(cv("matrix"))?,
            )
            .map_err(cv("write"))?;
        }
        if let Some(rig) = &self.rig {
            opencv::core::write_str(w, "rig", rig).map_err(cv("write"))?;
        }
        let text = fs.release_and_get_string().map_err(cv("FileStorage"))?;
        base::write_atomic(path, |w| w.write_all(text.as_bytes()))?;
        Ok(())
    }

    /// Read `path`. Errors name the file and the node.
    pub fn load(path: &Path) -> Result<Calibration> {
        let bad =
            |message: String| CalibrationError::File { path: path.to_owned(), action: "reading calibration", message };
        if !path.is_file() {
            return Err(bad("no such file; run `shadowless calibrate --rig R --out DIR` first".into()));
        }
        let fs = FileStorage::new(&path.to_string_lossy(), FileStorage_Mode::READ as i32, "")
            .map_err(|e| bad(format!("not OpenCV FileStorage: {}", e.message)))?;
        let node_mat = |name: &str| -> Result<Mat> {
            let n = fs.get(name).map_err(|e| bad(e.message))?;
            if n.empty().unwrap_or(true) {
                return Err(bad(format!("node `{name}` is missing")));
            }
            let m = n.mat().map_err(|e| bad(format!("node `{name}`: {}", e.message)))?;
            let mut f = Mat::default();
            m.convert_to(&mut f, opencv::core::CV_64F, 1.0, 0.0).map_err(|e| bad(e.message))?;
            Ok(f)
        };
        let m3 = |name: &str| -> Result<[[f64; 3]; 3]> {
            let m = node_mat(name)?;
            if m.rows() != 3 || m.cols() != 3 {
                return Err(bad(format!("node `{name}` is {}x{}, not 3x3", m.rows(), m.cols())));
            }
            let mut out = [[0.0; 3]; 3];
            for (r, row) in out.iter_mut().enumerate() {
                for (c, v) in row.iter_mut().enumerate() {
                    *v = *m.at_2d::<f64>(r as i32, c as i32).map_err(|e| bad(e.message))?;
                }
            }
            Ok(out)
        };
        let flat = |name: &str, n: usize| -> Result<Vec<f64>> {
            let m = node_mat(name)?;
            let total = (m.rows() * m.cols()) as usize;
            if total < n {
                return Err(bad(format!("node `{name}` has {total} values, needs {n}")));
            }
            let m = m.reshape(1, 1).map_err(|e| bad(e.message))?;
            (0..total).map(|i| m.at_2d::<f64>(0, i as i32).copied().map_err(|e| bad(e.message))).collect()
        };
        let dist = |name: &str| -> Result<[f64; 5]> {
            let v = flat(name, 4)?;
            let mut d = [0.0; 5];
            for (i, x) in v.iter().take(5).enumerate() {
                d[i] = *x;
            }
            Ok(d)
        };
        let size = |name: &str| -> Result<[usize; 2]> {
            let v = flat(name, 2)?;
            Ok([v[0] as usize, v[1] as usize])
        };
        let real = |name: &str| -> f64 { fs.get(name).and_then(|n| n.real()).unwrap_or(f64::NAN) };
        let t = flat("translation", 3)?;
        let camera = Intrinsics {
            size: size("image_size")?,
            matrix: m3("camera_matrix")?,
            distortion: dist("camera_distortion")?,
        };
        let stereo = Stereo {
            camera,
            camera_alone: camera,
            projector: Intrinsics {
                size: size("projector_size")?,
                matrix: m3("projector_matrix")?,
                distortion: dist("projector_distortion")?,
            },
            rotation: m3("rotation")?,
            translation: [t[0], t[1], t[2]],
            rms: real("rms"),
            camera_rms: real("camera_rms"),
            projector_rms: real("projector_rms"),
            per_pose_rms: Vec::new(),
            camera_std: [f64::NAN; 4],
            projector_std: [f64::NAN; 4],
        };
        let camera_in_plate = match fs.get("camera_to_plate_rotation").map(|n| n.empty().unwrap_or(true)) {
            Ok(false) => {
                let p = flat("camera_position_mm", 3)?;
                Some((m3("camera_to_plate_rotation")?, [p[0], p[1], p[2]]))
            }
            _ => None,
        };
        let rig = fs.get("rig").ok().filter(|n| !n.empty().unwrap_or(true)).and_then(|n| n.to_string().ok());
        Ok(Calibration { stereo, camera_in_plate, rig })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_calibration_of_known_poses_gives_those_poses_back_through_a_file() {
        let projector =
            Pinhole::looking_at(DVec3::new(30.0, -400.0, 350.0), DVec3::new(0.0, 0.0, 150.0), DVec3::Z, 1366, 768, 0.9)
                .unwrap();
        let camera = Pinhole::looking_at(
            DVec3::new(-60.0, -380.0, 300.0),
            DVec3::new(10.0, 0.0, 140.0),
            DVec3::Z,
            1280,
            1024,
            1.0,
        )
        .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("calibration.yaml");
        Calibration::of_poses(&projector, &camera, Some("r")).save(&path).unwrap();
        let (cal, lens) = Calibration::load_for_rig(&path, "r").unwrap();
        let back = cal.camera_lens().unwrap().pinhole;
        for (a, b) in [(&lens.pinhole, &projector), (&back, &camera)] {
            assert!(a.position.distance(b.position) < 1e-6, "{:?} {:?}", a.position, b.position);
            assert!(a.rotation.abs_diff_eq(b.rotation, 1e-9));
            assert_eq!((a.width, a.height), (b.width, b.height));
            assert!((a.fx - b.fx).abs() < 1e-9 && (a.cx - b.cx).abs() < 1e-9 && (a.cy - b.cy).abs() < 1e-9);
        }
        let e = Calibration::load_for_rig(&path, "other").unwrap_err().to_string();
        assert!(e.contains("made for rig `r`, not `other`"), "{e}");
    }
}
