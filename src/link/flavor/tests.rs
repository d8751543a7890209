//! Tests of the flavors: mode numbers both ways, aliases, failsafe
//! codes and announcements.

use super::*;
use crate::math::Real;
use crate::vehicle::FailsafeAction;

#[test]
fn px4_custom_modes_match_the_table() {
    let f = Flavor::Px4;
    let k = VehicleKind::Multirotor;
    assert_eq!(f.custom_mode(k, FlightMode::Hold), 50_593_792);
    assert_eq!(f.custom_mode(k, FlightMode::Guided), 393_216);
    assert_eq!(f.custom_mode(k, FlightMode::Land), 100_925_440);
    assert_eq!(f.custom_mode(k, FlightMode::Takeoff), 33_816_576);
    for m in [
        FlightMode::Manual,
        FlightMode::Stabilized,
        FlightMode::AltHold,
        FlightMode::PosHold,
        FlightMode::Guided,
        FlightMode::Mission,
        FlightMode::Takeoff,
        FlightMode::Land,
        FlightMode::ReturnToLaunch,
        FlightMode::Hold,
    ] {
        for f in [Flavor::Px4, Flavor::Ardupilot] {
            let cm = f.custom_mode(k, m);
            let back = f.decode_custom_mode(k, cm).expect("known");
            if f == Flavor::Px4 || !matches!(m, FlightMode::Manual | FlightMode::Takeoff) {
                assert_eq!(back, m, "{f:?} {m:?}");
            }
        }
    }
    assert_eq!(f.decode_set_mode(k, 4.0, 3.0), Some(FlightMode::Hold));
    assert_eq!(f.decode_set_mode(k, 9.0, 0.0), None);
    assert_eq!(f.decode_set_mode(k, f32::NAN, 0.0), None);
}

#[test]
fn datalink_loss_codes_round_trip_and_refuse_the_rest() {
    for f in [Flavor::Px4, Flavor::Ardupilot] {
        for a in [
            FailsafeAction::Disabled,
            FailsafeAction::Hold,
            FailsafeAction::ReturnToLaunch,
            FailsafeAction::Land,
        ] {
            let code = Real::from(f.datalink_loss_code(a));
            assert_eq!(f.datalink_loss_action(code), Some(a), "{f:?} {a:?}");
        }
        for bad in [-1.0, 0.5, 4.0, 6.0, 8.0, f64::NAN, f64::INFINITY] {
            assert_eq!(f.datalink_loss_action(bad), None, "{f:?} {bad}");
        }
    }
    let px4 = Flavor::Px4;
    assert_eq!(
        px4.datalink_loss_action(2.0),
        Some(FailsafeAction::ReturnToLaunch)
    );
    assert_eq!(px4.datalink_loss_action(5.0), None, "terminate");
    let apm = Flavor::Ardupilot;
    assert_eq!(
        apm.datalink_loss_action(1.0),
        Some(FailsafeAction::ReturnToLaunch)
    );
    assert_eq!(apm.datalink_loss_action(5.0), Some(FailsafeAction::Land));
    for smart_rtl_or_auto in [2.0, 3.0, 6.0] {
        assert_eq!(apm.datalink_loss_action(smart_rtl_or_auto), None);
    }
}

#[test]
fn ardupilot_poshold_is_flown_as_loiter_and_shown_as_poshold() {
    let (f, k) = (Flavor::Ardupilot, VehicleKind::Multirotor);
    assert_eq!(
        f.decode_custom_mode(k, copter::POSHOLD),
        Some(FlightMode::PosHold)
    );
    assert_eq!(
        f.shown_as(k, FlightMode::PosHold, copter::POSHOLD),
        Some(16)
    );
    // LOITER is the mode's own number: nothing to remember.
    assert_eq!(f.shown_as(k, FlightMode::PosHold, copter::LOITER), None);
    assert_eq!(Flavor::Px4.shown_as(k, FlightMode::PosHold, 16), None);
}

#[test]
fn ardupilot_rover_modes_round_trip() {
    let f = Flavor::Ardupilot;
    for k in [VehicleKind::Rover, VehicleKind::Boat] {
        assert_eq!(f.custom_mode(k, FlightMode::Hold), 4);
        assert_eq!(f.custom_mode(k, FlightMode::Mission), 10);
        assert_eq!(f.custom_mode(k, FlightMode::ReturnToLaunch), 11);
        assert_eq!(f.custom_mode(k, FlightMode::Guided), 15);
        assert_eq!(f.custom_mode(k, FlightMode::Manual), 0);
        for n in [0, 1, 3, 4, 5, 10, 11, 15] {
            let m = f.decode_custom_mode(k, n).expect("known");
            assert_eq!(f.custom_mode(k, m), n, "{k:?} {n}");
        }
        // SMART_RTL and FOLLOW would show as RTL and LOITER: refused.
        assert_eq!(f.decode_custom_mode(k, 12), None);
        assert_eq!(f.decode_custom_mode(k, 6), None);
        assert_eq!(f.decode_custom_mode(k, 7), None);
    }
}

#[test]
fn ardupilot_plane_modes_round_trip() {
    let f = Flavor::Ardupilot;
    let k = VehicleKind::FixedWing;
    assert_eq!(f.custom_mode(k, FlightMode::Hold), 12);
    assert_eq!(f.custom_mode(k, FlightMode::Guided), 15);
    assert_eq!(f.custom_mode(k, FlightMode::Takeoff), 13);
    assert_eq!(f.custom_mode(k, FlightMode::ReturnToLaunch), 11);
    for m in [
        FlightMode::Manual,
        FlightMode::Stabilized,
        FlightMode::AltHold,
        FlightMode::PosHold,
        FlightMode::Guided,
        FlightMode::Mission,
        FlightMode::Takeoff,
        FlightMode::ReturnToLaunch,
        FlightMode::Hold,
    ] {
        assert_eq!(
            f.decode_custom_mode(k, f.custom_mode(k, m)),
            Some(m),
            "{m:?}"
        );
    }
    // FBWA is flown as STABILIZE and shown as FBWA (the endpoint keeps
    // the number); CIRCLE would show as LOITER: refused.
    assert_eq!(f.decode_set_mode(k, 5.0, 0.0), Some(FlightMode::Stabilized));
    assert_eq!(f.shown_as(k, FlightMode::Stabilized, 5), Some(5));
    assert_eq!(f.shown_as(k, FlightMode::Stabilized, 2), None);
    assert_eq!(f.decode_set_mode(k, 1.0, 0.0), None);
    assert_eq!(f.decode_set_mode(k, 99.0, 0.0), None);
    // PX4 planes use the same main/sub encoding as multirotors.
    assert_eq!(Flavor::Px4.custom_mode(k, FlightMode::Hold), 50_593_792);
}
