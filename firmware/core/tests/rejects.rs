//! Property tests of the packet handler and the safety rules: it never panics, every reply is
//! 64 bytes, a rejected report (error reply) changes nothing at all, and no sequence of reports
//! and encoder replies (random frames, parity errors, alarms) moves a joint before enable,
//! drives a joint on a faulted reading, or drives it further past a limit.

#![allow(clippy::needless_range_loop)]

mod common;

use arborist_core::drivers::encoder::{self, EncoderFault};
use arborist_core::spec::{self, error};
use arborist_core::RobotParams;
use common::{calibrate_here, enabled_setpoint, firmware, Fw};
use proptest::prelude::*;

fn known_id() -> impl Strategy<Value = u32> {
    prop_oneof![
        Just(spec::status::ID),
        Just(spec::setpoint::ID),
        Just(spec::pid_config::ID),
        Just(spec::calibration::ID),
        Just(spec::gripper::ID),
        Just(error::ID),
        any::<u32>(),
    ]
}

/// Slot values biased towards the interesting ones: limits, non-finite, whole numbers.
fn slot_value() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(0.0f32),
        Just(1.0f32),
        (0u32..70).prop_map(|x| x as f32),
        -5000f32..5000.0,
        any::<f32>(),
    ]
}

fn structured_report() -> impl Strategy<Value = Vec<u8>> {
    (known_id(), proptest::array::uniform15(slot_value()))
        .prop_map(|(id, slots)| arborist_core::Report { id, slots }.encode().to_vec())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn arbitrary_bytes_never_panic_and_rejections_change_nothing(
        bytes in proptest::collection::vec(any::<u8>(), 0..100), warmup in 0u64..50) {
        let mut fw = firmware();
        for _ in 0..warmup {
            fw.hardware_mut().now_ms += 1;
            fw.tick();
        }
        let before = fw.clone();
        let reply = fw.handle(&bytes);
        prop_assert_eq!(reply.len(), 64);
        if u32::from_le_bytes([reply[0], reply[1], reply[2], reply[3]]) == error::ID {
            prop_assert_eq!(&fw, &before);
        }
    }

    #[test]
    fn structured_reports_never_panic_and_rejections_change_nothing(
        reports in proptest::collection::vec(structured_report(), 1..8)) {
        let mut fw = firmware();
        for bytes in reports {
            let before = fw.clone();
            let reply = fw.handle(&bytes);
            let id = u32::from_le_bytes([reply[0], reply[1], reply[2], reply[3]]);
            if id == error::ID {
                prop_assert_eq!(&fw, &before);
            } else {
                prop_assert_eq!(id, u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]));
            }
            fw.hardware_mut().now_ms += 1;
            fw.tick();
            for p in fw.hardware().joint_pulses_us {
                prop_assert!((1300.0..=1700.0).contains(&p));
            }
        }
    }

    /// Before enable, whatever the encoders send and the host asks, every output is at stop.
    #[test]
    fn nothing_moves_before_enable(
        replies in proptest::collection::vec(encoder_reply(), 1..300),
        reports in proptest::collection::vec(structured_report(), 0..6)) {
        let mut fw = firmware();
        for (k, (joint, frame)) in replies.into_iter().enumerate() {
            if let Some(bytes) = reports.get(k) {
                // Calibration is allowed; an enabled setpoint is not sent here.
                if !(bytes[0] == spec::setpoint::ID as u8 && enables(bytes)) {
                    fw.handle(bytes);
                }
            }
            inject(&mut fw, joint, frame);
            fw.hardware_mut().now_ms += 1;
            fw.tick();
            prop_assert_eq!(fw.hardware().joint_pulses_us, [1500.0; 3]);
        }
    }

    /// Enabled: a joint whose reading is faulted is at stop, and a joint measured beyond a limit
    /// gets no drive further out, whatever the encoders send.
    #[test]
    fn faults_and_limits_hold_whatever_the_encoders_send(
        replies in proptest::collection::vec(encoder_reply(), 1..300),
        target in proptest::array::uniform3(-400f32..400.0),
        velocity in proptest::array::uniform3(-1300f32..1300.0)) {
        let mut fw = firmware();
        calibrate_here(&mut fw);
        let reply = fw.handle(&enabled_setpoint(target.map(|t| t.clamp(-150.0, 200.0)), velocity));
        prop_assert_eq!(u32::from_le_bytes([reply[0], reply[1], reply[2], reply[3]]), spec::setpoint::ID);
        let params = RobotParams::BUILT_IN;
        for (joint, frame) in replies {
            inject(&mut fw, joint, frame);
            fw.hardware_mut().now_ms += 1;
            fw.tick();
            let s = fw.state();
            for j in 0..3 {
                let pulse = fw.hardware().joint_pulses_us[j];
                if s.encoder_fault[j] || s.last_reading[j].is_err() {
                    prop_assert_eq!(pulse, 1500.0, "joint {} drives on a faulted reading", j);
                }
                let q = s.position_ticks[j] * params.rad_per_tick();
                if q > params.joints[j].upper_rad {
                    prop_assert!(pulse <= 1500.0, "joint {} pushed past its upper limit", j);
                }
                if q < params.joints[j].lower_rad {
                    prop_assert!(pulse >= 1500.0, "joint {} pushed past its lower limit", j);
                }
            }
        }
    }
}

/// The frame an encoder sends in place of its angle reply: a good angle anywhere in the
/// revolution, a parity error, an alarm, an error flag, or any 16 bits at all.
fn encoder_reply() -> impl Strategy<Value = (usize, u16)> {
    let fault = prop_oneof![
        Just(EncoderFault::Parity),
        Just(EncoderFault::AlarmHigh),
        Just(EncoderFault::AlarmLow),
        Just(EncoderFault::ErrorFlag),
    ];
    let frame = prop_oneof![
        (0u16..4096).prop_map(encoder::encode_angle),
        ((0u16..4096), fault).prop_map(|(a, f)| encoder::encode_fault(a, f)),
        any::<u16>(),
    ];
    (0usize..3, frame)
}

fn inject(fw: &mut Fw, joint: usize, frame: u16) {
    fw.hardware_mut().chips[joint].next_reply = Some(frame);
}

fn enables(bytes: &[u8]) -> bool {
    arborist_core::Report::decode(bytes)
        .map(|r| r.slots[spec::setpoint::request::ENABLE] != 0.0)
        .unwrap_or(false)
}
