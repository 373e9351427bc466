//! The generated FK and Jacobians of `robots/arm.yaml` in a `#![no_std]`
//! static library: what a controller links for live compensation. No
//! allocation, sin and cos from libm.

#![no_std]

use core::panic::PanicInfo;

#[etalon::robot("robots/arm.yaml")]
pub struct Arm;

/// The end-effector pose for readings `q` (SI) as a row-major 4 x 4 matrix.
pub extern "C" fn arm_fk(q: &[f64; Arm::N], out: &mut [f64; 16]) {
    let pose = Arm::prepare(&Arm::NOMINAL).pose(q);
    *out = [0.0; 16];
    for r in 0..3 {
        for c in 0..3 {
            out[4 * r + c] = pose.rot[(r, c)];
        }
        out[4 * r + 3] = pose.pos[r];
    }
    out[15] = 1.0;
}

/// The 6 x n joint Jacobian (one twist per reading) for readings `q`, with
/// the parameters `xi` (SI): the calibrated vector of a controller.
pub extern "C" fn arm_joint_jacobian(xi: &[f64; Arm::P], q: &[f64; Arm::N], jac: &mut [[f64; 6]; Arm::N]) {
    Arm::prepare(xi).pose_joint_jacobian(q, jac);
}

/// The 6 x P parameter Jacobian.
pub extern "C" fn arm_param_jacobian(xi: &[f64; Arm::P], q: &[f64; Arm::N], jac: &mut [[f64; 6]; Arm::P]) {
    Arm::prepare(xi).pose_param_jacobian(q, jac);
}

#[panic_handler]
fn panic(_: &PanicInfo) -> ! {
    loop {}
}
