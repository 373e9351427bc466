//! Vision-based calibration (`docs/methods.md`, vision): pixels of target points,
//! with the camera and the target calibrated together with the robot.
//!
//! - Camera fixed in the world, target on the robot: the camera frame is the
//!   measurement frame (the base parameters place the robot in it), the
//!   target points are given in the tool frame: `P_c = mT_E(q) X`.
//! - Camera on the robot, target fixed: the tool frame is the camera frame,
//!   the points are given in the world frame: `P_c = mT_E(q)^-1 X`; the world
//!   frame itself is not measured (the base is a gauge, held at nominal).
//!
//! Unknowns `[xi | fx fy cx cy k1 k2 p1 p2 | X_1 .. X_J]`; residual of each
//! observed point `(uv_measured - uv) / sigma` (2 rows), Jacobian by the
//! chain rule: `d uv / dP_c` (camera) times `dP_c/dxi` from the twist
//! columns, `dP_c/dX` a rotation, `d uv / d intrinsics` directly.

//!
//! By concern: `setup` (the setup file and its guesses), `data` (the
//! pixels), `problem` (residuals and Jacobian, reprojection), `start`
//! (the closed forms: Zhang, hand-eye, DLT) and `fit` (the unknowns, the
//! driver's experiment, the calibrated camera and target).

mod data;
mod fit;
mod problem;
mod setup;
mod start;

pub use crate::board::dlt_pose;
pub use crate::pose::{pose_of_vector, vector_of_pose};
pub use data::*;
pub use fit::*;
pub use problem::*;
pub use setup::*;
pub use start::*;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Model, ModelError};

    fn model() -> Model {
        Model::from_yaml_str(
            "name: arm\nunits: { length: mm, angle: rad }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\n",
            "arm.yaml",
        )
        .unwrap()
    }

    fn setup(target: &str) -> Result<Setup, ModelError> {
        let src = format!("image: {{ width: 640, height: 480 }}\nmounting: on-robot\n{target}");
        Setup::from_yaml_str(&src, "setup.yaml", &model())
    }

    #[test]
    fn a_board_grid_is_read_in_the_files_unit() {
        let s = setup("board:\n  grid: { cols: 9, rows: 6, spacing: 25 }\n  pose: [100, 0, 0, 0, 0, 0.5]\n").unwrap();
        assert_eq!(s.points.len(), 54);
        assert!((s.points[1].x - 0.025).abs() < 1e-15);
        assert_eq!(
            s.board,
            Some(Board {
                pose: Some([0.1, 0.0, 0.0, 0.0, 0.0, 0.5])
            })
        );
        assert!(s.intrinsics.is_none());
        assert!(s.board_unknowns());
        // The target points go through the pose.
        assert!((s.target_points()[0].x - 0.1).abs() < 1e-15);
        // Written back, read again: the same setup.
        let again = Setup::from_yaml_str(
            &s.to_yaml(
                &model(),
                &[1000.0, 1000.0, 320.0, 240.0, 0.0, 0.0, 0.0, 0.0],
                &s.points,
                None,
                &[],
            ),
            "again.yaml",
            &model(),
        )
        .unwrap();
        // Lengths go through millimetres and back: equal to rounding.
        assert!(again.points.iter().zip(&s.points).all(|(a, b)| (a - b).norm() < 1e-15));
        let (a, b) = (again.board.unwrap().pose.unwrap(), s.board.unwrap().pose.unwrap());
        assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-15), "{a:?} {b:?}");
    }

    #[test]
    fn bad_boards_are_named() {
        let cases = [
            (
                "board:\n  points: [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\n",
                "board",
                "at least 4 points",
            ),
            (
                "board:\n  points: [[0, 0, 0], [1, 1, 0], [2, 2, 0], [3, 3, 0]]\n",
                "board",
                "one line",
            ),
            (
                "board:\n  grid: { cols: 3, rows: 3, spacing: -1 }\n",
                "board.grid.spacing",
                "positive",
            ),
            ("board:\n  pose: [0, 0, 0, 0, 0, 0]\n", "board", "`points`"),
            (
                "points: [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]\nboard:\n  grid: { cols: 3, rows: 3, spacing: 1 }\n",
                "points",
                "not both",
            ),
            ("", "board", "target is missing"),
            (
                "board:\n  grid: { cols: 3, rows: 3, spacing: 1 }\nfixed: [board]\n",
                "fixed",
                "give its pose",
            ),
        ];
        for (target, key, message) in cases {
            let e = setup(target).expect_err(target);
            assert_eq!(e.key, key, "{target}: {e}");
            assert!(e.to_string().contains(message), "{target}: {e}");
        }
        // A board on the flange is the tool frame: holding it is the robot file's job.
        let src = "image: { width: 640, height: 480 }\nmounting: fixed\nboard:\n  grid: { cols: 3, rows: 3, spacing: 1 }\nfixed: [board]\n";
        let e = Setup::from_yaml_str(src, "setup.yaml", &model()).unwrap_err();
        assert!(e.to_string().contains("hold it in the robot file"), "{e}");
    }
}
