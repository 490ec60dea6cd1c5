//! Property tests of the packet handler: it never panics, every reply is 64 bytes, and a
//! rejected report (error reply) changes nothing at all.

#![allow(clippy::needless_range_loop)]

mod common;

use arborist_core::spec::{self, error};
use common::firmware;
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
            for (j, t) in fw.hardware().torques_nm.iter().enumerate() {
                prop_assert!(t.abs() <= fw.params().joints[j].max_torque_nm);
            }
        }
    }
}
