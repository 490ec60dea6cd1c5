//! The built-in parameters that build.rs bakes in are the ones the description gives at run
//! time (`RobotParams::from_description`, what the simulator uses for a user's file).

mod common;

use arborist_core::RobotParams;

#[test]
fn built_in_params_are_the_shipped_description() {
    let d = common::description();
    assert_eq!(RobotParams::from_description(&d), RobotParams::BUILT_IN);
    let shoulder = RobotParams::BUILT_IN.joints[1];
    // 2.94 N·m at 7.4 V, run at 8.4 V, through 36:84.
    assert!((shoulder.stall_torque_nm - 2.94 * 8.4 / 7.4 * 84.0 / 36.0).abs() < 1e-3);
    assert_eq!(RobotParams::BUILT_IN.servo.stop_us, 1500.0);
}
