//! The closed-form start: intrinsics from the board's homographies (Zhang),
//! the camera mount by hand-eye (AX = XB), the placement by DLT.

use crate::board::dlt_pose;
use crate::calibrate::CalibrationError;
use crate::calibrate::driver::Unknowns;
use crate::camera::INTRINSICS;
use crate::model::FrameRef;
use crate::model::{Model, Unit};
use crate::pose::Pose;
use crate::pose::{pose_of_vector, vector_of_pose};
use crate::robot::Robot;
use nalgebra::{Matrix3, Vector3};

use super::*;

/// Start of a free-points calibration: the camera placement by DLT over
/// all observations, with the initial intrinsics (distortion ignored for
/// the start), where the nominal placement reprojects worse than 5 % of the
/// image width: rewriting a good nominal camera mount as a new six-tuple
/// would put its alpha near 0, where the tuple is nearly singular.
pub(super) fn place_camera<R: Robot>(
    robot: &R,
    data: &VisionData,
    setup: &Setup,
    k0: [f64; 8],
    xi: &mut [f64],
    notes: &mut Vec<String>,
) -> Result<(), CalibrationError> {
    let model = robot.model();
    let start0: Vec<f64> = xi
        .iter()
        .copied()
        .chain(k0)
        .chain(setup.points.iter().flat_map(|v| [v.x, v.y, v.z]))
        .collect();
    let nominal_rms = rms_at(robot, data, setup, start0);
    let place = nominal_rms > 0.05 * setup.image.0;
    let xy: Vec<(f64, f64)> = data
        .obs
        .iter()
        .map(|o| ((o.2[0] - k0[2]) / k0[0], (o.2[1] - k0[3]) / k0[1]))
        .collect();
    match setup.mounting {
        _ if !place => {}
        Mounting::Fixed => {
            let base = crate::frames::free_indices(model, FrameRef::Base);
            if let Some(bi) = base {
                let mut x0 = xi.to_vec();
                for &k in &bi {
                    x0[k] = 0.0;
                }
                let prep = robot.prepare(&x0);
                let pts: Vec<Vector3<f64>> = data
                    .obs
                    .iter()
                    .map(|o| robot.pose(&prep, &data.q[o.0]).transform_point(&setup.points[o.1]))
                    .collect();
                let t = dlt_pose(&pts, &xy).ok_or(CalibrationError::CameraPlacement)?;
                crate::frames::write_in(model, FrameRef::Base, &bi, &t, xi);
            } else {
                notes.push("some base parameters are fixed: the camera placement is not initialised".into());
            }
        }
        Mounting::OnRobot => {
            let tool = crate::frames::free_indices(model, FrameRef::Tool);
            if let Some(ti) = tool {
                let mut x0 = xi.to_vec();
                for &k in &ti {
                    x0[k] = 0.0;
                }
                let prep = robot.prepare(&x0);
                // Points in the flange frame of each pose; camera = flange * tool.
                let pts: Vec<Vector3<f64>> = data
                    .obs
                    .iter()
                    .map(|o| {
                        robot
                            .pose(&prep, &data.q[o.0])
                            .inverse()
                            .transform_point(&setup.points[o.1])
                    })
                    .collect();
                let t = dlt_pose(&pts, &xy).ok_or(CalibrationError::CameraPlacement)?;
                crate::frames::write_in(model, FrameRef::Tool, &ti, &t.inverse(), xi);
            } else {
                notes.push("some tool parameters are fixed: the camera mount is not initialised".into());
            }
        }
    }
    Ok(())
}

/// The observations of each pose.
pub(super) fn by_pose(data: &VisionData) -> Vec<Vec<&Observation>> {
    let mut seen = vec![Vec::new(); data.q.len()];
    for o in &data.obs {
        seen[o.0].push(o);
    }
    seen
}

/// The intrinsics the fit starts from: the setup's, or Zhang's closed
/// form from the homographies of a flat board's views (distortion zero).
pub(super) fn start_intrinsics(
    data: &VisionData,
    setup: &Setup,
    notes: &mut Vec<String>,
) -> Result<[f64; 8], CalibrationError> {
    if let Some(k) = setup.intrinsics {
        return Ok(k);
    }
    let plane = match setup.board.as_ref().map(|_| crate::board::shape(&setup.points)) {
        Some(Ok(crate::board::Shape::Flat(plane))) => plane,
        Some(Err(why)) => return Err(CalibrationError::Board(why)),
        _ => return Err(CalibrationError::NoIntrinsics),
    };
    let hs: Vec<Matrix3<f64>> = by_pose(data)
        .iter()
        .enumerate()
        .map(|(i, obs)| {
            type Pairs = Vec<(f64, f64)>;
            let (ab, uv): (Pairs, Pairs) = obs
                .iter()
                .map(|o| {
                    let q = plane.transform_point(&setup.points[o.1]);
                    ((q.x, q.y), (o.2[0], o.2[1]))
                })
                .unzip();
            crate::board::homography(&ab, &uv).ok_or_else(|| CalibrationError::BoardView {
                pose: data.labels[i].clone(),
                points: obs.len(),
                line: obs.first().map_or(0, |o| o.3),
            })
        })
        .collect::<Result<_, _>>()?;
    let k = crate::board::zhang(&hs, setup.image).ok_or(CalibrationError::NoIntrinsics)?;
    notes.push(format!(
        "the intrinsics were started in closed form from {} views of the board (Zhang): fx {:.1}, fy {:.1}, cx {:.1}, cy {:.1} px",
        hs.len(),
        k[0],
        k[1],
        k[2],
        k[3]
    ));
    Ok([k[0], k[1], k[2], k[3], 0.0, 0.0, 0.0, 0.0])
}

/// At most this many views refine the intrinsics of the start.
pub(super) const START_VIEWS: usize = 40;

/// The closed-form start refined on the pixels, camera alone (see
/// [`crate::board::refine_views`]): the intrinsics (unless the setup holds
/// one) on at most [`START_VIEWS`] views spread over the data, then each
/// view's board pose on its own with those intrinsics. A refinement that
/// does not lower the reprojection keeps the closed form.
pub(super) fn refine_start(setup: &Setup, seen: &[Vec<&Observation>], k0: &mut [f64; 8], cams: &mut [Pose]) {
    let flat = |views: &[usize]| -> Vec<(usize, usize, [f64; 2])> {
        views
            .iter()
            .enumerate()
            .flat_map(|(v, &i)| seen[i].iter().map(move |o| (v, o.1, o.2)))
            .collect()
    };
    if (0..8).all(|k| !setup.held(k)) {
        let step = cams.len().div_ceil(START_VIEWS);
        let views: Vec<usize> = (0..cams.len()).step_by(step.max(1)).collect();
        let poses: Vec<Pose> = views.iter().map(|&i| cams[i]).collect();
        if let Some((k, _)) = crate::board::refine_views(&setup.points, &flat(&views), *k0, &poses, false) {
            *k0 = k;
        }
    }
    for (i, cam) in cams.iter_mut().enumerate() {
        if let Some((_, p)) = crate::board::refine_views(&setup.points, &flat(&[i]), *k0, &[*cam], true) {
            *cam = p[0];
        }
    }
}

/// Start of a board calibration, in closed form (`docs/methods.md`, vision
/// with a board): the board's pose in the camera of each image (a
/// homography, or the DLT for a solid board), then the hand-eye equation
/// `A X = X B` over every pair of images for the mount the fit estimates
/// (the camera on the flange, or the board on the flange), then the
/// remaining frame (the board in the world, or the camera placement) as the
/// mean over the images. The robot file's frames and the setup's board pose
/// compete with the closed form; the start that reprojects best wins.
/// Writes the mount and placement into `xi`; returns the board's pose in
/// the world for a camera on the robot.
pub(super) fn board_start<R: Robot>(
    robot: &R,
    data: &VisionData,
    setup: &Setup,
    k0: &mut [f64; 8],
    xi: &mut [f64],
    notes: &mut Vec<String>,
) -> Result<Option<[f64; 6]>, CalibrationError> {
    let model = robot.model();
    let shape = crate::board::shape(&setup.points).map_err(CalibrationError::Board)?;
    let seen = by_pose(data);
    let mut cams: Vec<Pose> = seen
        .iter()
        .enumerate()
        .map(|(i, obs)| {
            let pts: Vec<Vector3<f64>> = obs.iter().map(|o| setup.points[o.1]).collect();
            let xy: Vec<(f64, f64)> = obs
                .iter()
                .map(|o| ((o.2[0] - k0[2]) / k0[0], (o.2[1] - k0[3]) / k0[1]))
                .collect();
            crate::board::pose_in_camera(shape, &pts, &xy).ok_or_else(|| CalibrationError::BoardView {
                pose: data.labels[i].clone(),
                points: obs.len(),
                line: obs.first().map_or(0, |o| o.3),
            })
        })
        .collect::<Result<_, _>>()?;
    refine_start(setup, &seen, k0, &mut cams);
    let frame = |at: FrameRef| crate::frames::free_indices(model, at);
    let of = |x: &[f64], i: &[usize; 6]| crate::frames::pose_in(model, FrameRef::Tool, i, x);
    let fixed = setup.mounting == Mounting::Fixed;
    // The mount the hand-eye equation gives (the tool frame either way) and,
    // for a fixed camera, its placement (the base frame): zeroed in the
    // flange poses when they are free, part of them when they are not.
    let tool = frame(FrameRef::Tool);
    let base = if fixed { frame(FrameRef::Base) } else { None };
    let mut x0 = xi.to_vec();
    for &k in tool.iter().chain(base.iter()).flatten() {
        x0[k] = 0.0;
    }
    let prep = robot.prepare(&x0);
    let flange: Vec<Pose> = data.q.iter().map(|q| robot.pose(&prep, q)).collect();
    let mut tools = Vec::new();
    let guess = setup.board.as_ref().and_then(|b| b.pose).map(|v| pose_of_vector(&v));
    match (&tool, fixed, guess) {
        (Some(_), true, Some(g)) => tools.push(g),
        (None, true, Some(_)) => notes
            .push("some tool parameters are fixed: the board's pose on the flange from the setup is not used".into()),
        _ => {}
    }
    tools.push(tool.as_ref().map_or(Pose::identity(), |t| of(xi, t)));
    let mut hand_eye = None;
    if tool.is_some() {
        let motions: Vec<(Pose, Pose)> = crate::handeye::pairs(data.q.len(), 2000)
            .into_iter()
            .map(|(i, j)| {
                let a = flange[j].inverse().compose(&flange[i]);
                let b = if fixed {
                    cams[j].inverse().compose(&cams[i])
                } else {
                    cams[j].compose(&cams[i].inverse())
                };
                (a, b)
            })
            .collect();
        hand_eye = crate::handeye::solve_ax_xb(&motions);
        match hand_eye {
            Some(x) => tools.push(x),
            None => notes.push(
                "the poses turn about fewer than two distinct axes: the mount cannot be started in closed form, the robot file's starts the fit".into(),
            ),
        }
    }
    // A candidate written into `x`: the mount as the tool, a fixed camera's
    // placement as the base; a board's world pose is returned.
    let place = |x: &mut [f64], t: &Pose, other: Option<Pose>| -> Option<[f64; 6]> {
        for (which, ix, frame) in [
            (FrameRef::Tool as FrameRef, &tool, Some(*t)),
            (FrameRef::Base, &base, other.filter(|_| fixed)),
        ] {
            if let (Some(ix), Some(f)) = (ix, frame) {
                crate::frames::write_in(model, which, ix, &f, x);
            }
        }
        other.filter(|_| !fixed).map(|b| vector_of_pose(&b))
    };
    // Candidates: (tool, base or board pose) and their reprojection.
    let mut best: Option<(f64, usize, Pose, Option<Pose>)> = None;
    for (ti, t) in tools.iter().enumerate() {
        // The other frame: the camera placement (camera_T_world = C_i T^-1
        // F_i^-1 over the images) for a fixed camera, the board in the world
        // (F_i T C_i) for a camera on the robot; `None` where it is not free.
        let placed: Vec<Pose> = cams
            .iter()
            .zip(&flange)
            .map(|(c, f)| {
                if fixed {
                    c.compose(&t.inverse()).compose(&f.inverse())
                } else {
                    f.compose(t).compose(c)
                }
            })
            .collect();
        let others: Vec<Option<Pose>> = match (fixed, &base) {
            (true, None) => vec![None],
            (true, Some(b)) => [Some(of(xi, b)), crate::handeye::mean(&placed)]
                .into_iter()
                .filter(Option::is_some)
                .collect(),
            // A held board stays where the setup puts it.
            (false, _) if setup.held(8 + 3 * setup.points.len()) => vec![guess],
            (false, _) => [crate::handeye::mean(&placed), guess]
                .into_iter()
                .filter(Option::is_some)
                .collect(),
        };
        for other in others {
            let mut x = xi.to_vec();
            let board = place(&mut x, t, other);
            let full: Vec<f64> = x
                .iter()
                .copied()
                .chain(*k0)
                .chain(setup.points.iter().flat_map(|v| [v.x, v.y, v.z]))
                .chain(board.into_iter().flatten())
                .collect();
            let rms = rms_at(robot, data, setup, full);
            if best.as_ref().is_none_or(|b| rms < b.0) {
                best = Some((rms, ti, *t, other));
            }
        }
    }
    let Some((rms, ti, t, other)) = best else {
        return Err(CalibrationError::HandEye);
    };
    if hand_eye.is_some() && ti == tools.len() - 1 {
        notes.push(format!(
            "the {} was started in closed form (board poses per image, hand-eye AX = XB): {rms:.1} px at the start",
            if fixed {
                "board's pose on the flange"
            } else {
                "camera mount"
            }
        ));
    }
    let board = place(xi, &t, other);
    if !fixed && board.is_none() {
        return Err(CalibrationError::HandEye);
    }
    Ok(board)
}

/// Calibrates robot, camera and target together.
/// The robot where [`calibrate`]'s start places it: the model with the
/// camera mount and placement (and, for a fixed camera, the board on the
/// flange) from the closed forms, before the bundle. What the command line
/// chooses the frames' form at (`crate::frames::condition`).
pub fn started_model<R: Robot>(robot: &R, data: &VisionData, setup: &Setup) -> Result<Model, CalibrationError> {
    let mut xi = robot.model().xi();
    start(robot, data, setup, &mut xi, &mut Vec::new())?;
    Ok(robot.model().with_xi(&xi))
}

/// The closed-form start: the intrinsics, and the camera's frames written
/// into `xi`; with a board, the board's world pose (camera on the robot).
pub(super) fn start<R: Robot>(
    robot: &R,
    data: &VisionData,
    setup: &Setup,
    xi: &mut [f64],
    notes: &mut Vec<String>,
) -> Result<([f64; 8], Option<[f64; 6]>), CalibrationError> {
    let mut k0 = start_intrinsics(data, setup, notes)?;
    let board = if setup.board.is_some() {
        board_start(robot, data, setup, &mut k0, xi, notes)?
    } else {
        place_camera(robot, data, setup, k0, xi, notes)?;
        None
    };
    Ok((k0, board))
}

/// The unknowns of a vision calibration from the closed-form start
/// (intrinsics `k0`, the camera's frames in the model's parameters, the
/// board's world pose where it has one): `[xi | intrinsics | points |
/// board]`, the held ones and the gauge left out of the candidates (a
/// world frame no camera measures; the robot's scale where only free
/// points are seen), with a note for each.
pub(crate) fn unknowns(
    model: &Model,
    xi: &[f64],
    setup: &Setup,
    k0: [f64; 8],
    board: Option<[f64; 6]>,
    observations: usize,
    mut notes: Vec<String>,
) -> Unknowns {
    use crate::methods::constrained::{Constraint, gauge_parameters, has_length_reference};
    let p = model.n_free();
    let mut names = model.free_names();
    names.extend(INTRINSICS.iter().map(|s| s.to_string()));
    for k in 1..=setup.points.len() {
        names.extend(["x", "y", "z"].iter().map(|c| format!("point[{k}].{c}")));
    }
    if board.is_some() {
        names.extend(["x", "y", "z", "rx", "ry", "rz"].iter().map(|c| format!("board.{c}")));
    }
    let start: Vec<f64> = xi
        .iter()
        .copied()
        .chain(k0)
        .chain(setup.points.iter().flat_map(|v| [v.x, v.y, v.z]))
        .chain(board.into_iter().flatten())
        .collect();
    let mut candidates: Vec<usize> = (0..names.len()).filter(|&k| k < p || !setup.held(k - p)).collect();
    let points_fixed = (0..setup.points.len() * 3).all(|k| setup.held(8 + k));
    // A board placed by unknowns of its own moves the world with it, like
    // free points do.
    let board_free = board.is_some() && !setup.held(8 + 3 * setup.points.len());
    if setup.mounting == Mounting::OnRobot && (!points_fixed || board_free) {
        let gauge = gauge_parameters(model, Constraint::Ball);
        candidates.retain(|k| !gauge.contains(k));
        notes.push(format!(
            "the world frame is not measured: {} only move the robot with the target and are held at their nominal values",
            gauge.iter().map(|&k| names[k].as_str()).collect::<Vec<_>>().join(", ")
        ));
    }
    if !points_fixed
        && !has_length_reference(model, Constraint::Ball)
        && let Some(k) = crate::methods::constrained::longest_joint_length(model)
    {
        candidates.retain(|&c| c != k);
        notes.push(format!(
                "a camera sees directions, not lengths: with free target points the robot's scale is invisible; {} is held at its nominal value as the length reference (fix the target points or a known length)",
                names[k]
            ));
    }
    let units = model
        .free_params()
        .map(|p| p.unit())
        .chain([Unit::Ratio; 8])
        .chain(std::iter::repeat_n(Unit::Length, 3 * setup.points.len()))
        .chain(
            board
                .map(|_| {
                    [
                        Unit::Length,
                        Unit::Length,
                        Unit::Length,
                        Unit::Angle,
                        Unit::Angle,
                        Unit::Angle,
                    ]
                })
                .into_iter()
                .flatten(),
        )
        .collect();
    Unknowns {
        units,
        p,
        reference: start.clone(),
        start,
        names,
        candidates,
        observations,
        notes,
    }
}
