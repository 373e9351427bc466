//! The base and tool frames as poses: reading and writing a frame's six
//! parameters in its own form (Khalil's or `x .. yaw`, `docs/model.md`),
//! and choosing the form that is well conditioned for a given pose.

use crate::model::{FrameForm, FrameRef, Model};
use crate::pose::Pose;

/// Indices into `xi` of the frame's six parameters, in its form's order,
/// where all six are free.
pub fn free_indices(model: &Model, which: FrameRef) -> Option<[usize; 6]> {
    let kinds = model.frame(which).form.kinds();
    let mut out = [0; 6];
    for (o, k) in out.iter_mut().zip(kinds) {
        *o = model.free_params().position(|p| p.at == which.param(k))?;
    }
    Some(out)
}

/// The frame's pose with its six parameters read from `xi` at `idx`.
pub fn pose_in(model: &Model, which: FrameRef, idx: &[usize; 6], xi: &[f64]) -> Pose {
    Pose::of_form(model.frame(which).form, &idx.map(|i| xi[i]))
}

/// Writes `pose` as the frame's six parameters into `xi` at `idx`.
pub fn write_in(model: &Model, which: FrameRef, idx: &[usize; 6], pose: &Pose, xi: &mut [f64]) {
    for (&i, v) in idx.iter().zip(pose.to_form(model.frame(which).form)) {
        xi[i] = v;
    }
}

/// Sets the model's frame to `pose` in the frame's form.
pub fn set_pose(model: &mut Model, which: FrameRef, pose: &Pose) {
    let form = model.frame(which).form;
    model.set_frame(which, pose.to_form(form));
}

/// How far a pose is from the singularity of each form: |sin alpha| of
/// Khalil's six-tuple (0 where z is parallel to the reference's z) and
/// |cos pitch| of roll-pitch-yaw (0 where x is along the reference's z).
pub fn conditioning(pose: &Pose) -> (f64, f64) {
    let z = pose.rot.column(2);
    let x = pose.rot.column(0);
    (z[0].hypot(z[1]), x[0].hypot(x[1]))
}

/// Below this |sin alpha| (10 degrees) Khalil's form is ill conditioned:
/// gamma and theta (and b and r) are nearly one motion, and a turn about
/// the common normal's perpendicular needs gamma and theta to swing apart.
pub const KHALIL_LIMIT: f64 = 0.173_648_177_666_930_35;

/// Whether Khalil's six-tuple of `pose` writes it as large values that
/// cancel: b, d and r together more than twice the frame's distance (and
/// more than 1 mm), as where the z axes meet far from both origins.
pub fn khalil_cancels(pose: &Pose) -> bool {
    let k = pose.to_khalil();
    k[1].abs() + k[3].abs() + k[5].abs() > 2.0 * pose.pos.norm() + 1e-3
}

/// The form a free frame at `pose` is best estimated in: the current one
/// unless it is ill conditioned there, or (Khalil's) writes the frame as
/// large cancelling values while the other form is well conditioned.
pub fn best_form(current: FrameForm, pose: &Pose) -> FrameForm {
    let (khalil, rpy) = conditioning(pose);
    match current {
        FrameForm::Khalil if rpy >= KHALIL_LIMIT && (khalil < KHALIL_LIMIT || khalil_cancels(pose)) => {
            FrameForm::XyzRpy
        }
        FrameForm::XyzRpy if rpy < KHALIL_LIMIT && khalil > rpy => FrameForm::Khalil,
        f => f,
    }
}

/// The model with each wholly free frame whose form is ill conditioned where
/// `started` (the same robot where a fit starts; `None`: `model` itself, at
/// its nominal) puts it rewritten in the other form, the same transform; with
/// a sentence per change for the report. A frame with some parameters fixed
/// keeps its form, since the fixed values are the user's.
pub fn condition(model: &Model, started: Option<&Model>) -> (Model, Vec<String>) {
    let at = started.unwrap_or(model);
    let mut m = model.clone();
    let mut notes = Vec::new();
    for (which, label, parent) in [
        (FrameRef::Base, "base", "the world's"),
        (FrameRef::Tool, "tool", "the flange's"),
    ] {
        if free_indices(&m, which).is_none() {
            continue;
        }
        let f = *m.frame(which);
        let nominal = Pose::of_frame6(&f);
        let pose = Pose::of_frame6(at.frame(which));
        let form = best_form(f.form, &pose);
        if form == f.form {
            continue;
        }
        m = m.with_frame_form(which, form, nominal.to_form(form));
        let why = match form {
            FrameForm::XyzRpy if conditioning(&pose).0 >= KHALIL_LIMIT => {
                "Khalil's b, d and r would be large values that cancel".to_string()
            }
            FrameForm::XyzRpy => format!(
                "its z axis is within 10 degrees of {parent} z, where Khalil's gamma and theta (b and r) are one motion"
            ),
            FrameForm::Khalil => {
                format!("its x axis is within 10 degrees of {parent} z, where roll and yaw are one motion")
            }
        };
        let keys: Vec<&str> = form.kinds().iter().map(|k| k.key()).collect();
        notes.push(format!(
            "the {label} frame is estimated and written as {}: {why}",
            keys.join(", ")
        ));
    }
    (m, notes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{ParamKind, ParamRef};

    #[test]
    fn forms_round_trip_and_condition() {
        for v in [
            [0.3, -0.2, 0.5, 0.1, -0.4, 2.9],
            [0.0, 0.0, 0.1, 0.0, 0.0, 0.0],
            [1.0, 2.0, 3.0, 3.0, 1.2, -3.1],
        ] {
            let p = Pose::xyz_rpy(v[0], v[1], v[2], v[3], v[4], v[5]);
            let back = p.to_xyz_rpy();
            for (a, b) in v.iter().zip(back) {
                assert!((a - b).abs() < 1e-12, "{v:?} -> {back:?}");
            }
        }
        // Gimbal lock: pitch = pi/2, the pose is still reproduced.
        let p = Pose::xyz_rpy(0.1, 0.2, 0.3, 0.4, std::f64::consts::FRAC_PI_2, 0.0);
        let k = p.to_xyz_rpy();
        let q = Pose::xyz_rpy(k[0], k[1], k[2], k[3], k[4], k[5]);
        assert!((p.rot - q.rot).norm() < 1e-12);
        // Near-vertical z: Khalil is ill conditioned, x .. yaw is chosen.
        let tilt = Pose::xyz_rpy(0.1, 0.0, 0.5, 0.02, -0.01, 1.0);
        assert_eq!(best_form(FrameForm::Khalil, &tilt), FrameForm::XyzRpy);
        // z horizontal, x along the reference z: x .. yaw is at its
        // singularity, Khalil's form is kept (or chosen back).
        let side = Pose::khalil(
            0.2,
            0.1,
            std::f64::consts::FRAC_PI_2,
            0.3,
            -std::f64::consts::FRAC_PI_2,
            0.0,
        );
        assert!(conditioning(&side).1 < 1e-12);
        assert_eq!(best_form(FrameForm::Khalil, &side), FrameForm::Khalil);
        assert_eq!(best_form(FrameForm::XyzRpy, &side), FrameForm::Khalil);
        // A tilted frame far out: Khalil's form is regular but writes b and
        // r as metres that cancel; x .. yaw is chosen.
        let far = Pose::khalil(2.05, 2.371, 0.592, 1.337, -2.974, -2.441);
        assert!(conditioning(&far).0 > KHALIL_LIMIT && khalil_cancels(&far));
        assert_eq!(best_form(FrameForm::Khalil, &far), FrameForm::XyzRpy);
        // The positioner's base (alpha 90 degrees, b 0.525, r 0.7) is kept.
        let positioner = Pose::khalil(0.0, 0.525, std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.7);
        assert_eq!(best_form(FrameForm::Khalil, &positioner), FrameForm::Khalil);
    }

    #[test]
    fn condition_rewrites_a_free_frame_and_keeps_a_held_one() {
        let src = "name: t\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\n  - { sigma: 0, alpha: 90, d: 0.3, theta: 0, r: 0 }\nbase: { b: 0.2 }\ntool: { r: 0.1 }\nfixed: [base.b]\n";
        let m = Model::from_yaml_str(src, "t.yaml").unwrap();
        let (c, notes) = condition(&m, None);
        assert_eq!(
            c.base.form,
            FrameForm::Khalil,
            "a frame with a held parameter keeps its form"
        );
        assert_eq!(c.tool.form, FrameForm::XyzRpy);
        assert_eq!(notes.len(), 1);
        assert!(notes[0].contains("tool frame") && notes[0].contains("x, y, z, roll, pitch, yaw"));
        let names: Vec<String> = c.params.iter().map(|p| p.name.clone()).collect();
        assert_eq!(
            names[names.len() - 6..],
            ["tool.x", "tool.y", "tool.z", "tool.roll", "tool.pitch", "tool.yaw"]
        );
        assert_eq!(c.value(ParamRef::Tool(ParamKind::Z)), 0.1);
        // The same transform: the chain's pose is unchanged.
        let (a, b) = (crate::Chain::new(m), crate::Chain::new(c));
        use crate::Robot;
        let q = [0.3, -0.7];
        let pa = a.pose(&a.prepare(&a.model().xi()), &q);
        let pb = b.pose(&b.prepare(&b.model().xi()), &q);
        assert!((pa.pos - pb.pos).norm() < 1e-15 && (pa.rot - pb.rot).norm() < 1e-15);
    }
}
