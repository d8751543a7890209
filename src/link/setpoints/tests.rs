//! Tests of the setpoint decoders: masks, frames, ranges and the
//! refusal of non-finite fields.

use super::*;
use crate::math::UnitQuaternion;
use approx::assert_relative_eq;

fn frame() -> LocalFrame {
    LocalFrame::new(GeoPoint {
        lat_deg: 47.397742,
        lon_deg: 8.545594,
        alt_msl_m: 488.0,
    })
}

#[test]
fn masked_zero_quaternion_is_not_normalised() {
    let m = SET_ATTITUDE_TARGET_DATA {
        q: [0.0; 4],
        body_roll_rate: 0.3,
        thrust: 0.6,
        type_mask: AttitudeTargetTypemask::from_bits_truncate(128 | 2 | 4),
        ..SET_ATTITUDE_TARGET_DATA::default()
    };
    let t = attitude_target(&m).expect("rates-only target");
    assert!(t.attitude.is_none());
    let r = t.rates_frd_radps.expect("rates");
    assert_relative_eq!(r.x, 0.3, epsilon = 1e-6);
    assert_eq!(r.y, 0.0);
    assert_relative_eq!(t.thrust, 0.6, epsilon = 1e-6);
}

#[test]
fn attitude_target_rejects_zero_quaternion_and_nan() {
    let m = SET_ATTITUDE_TARGET_DATA {
        q: [0.0; 4],
        type_mask: AttitudeTargetTypemask::from_bits_truncate(7),
        ..SET_ATTITUDE_TARGET_DATA::default()
    };
    assert!(attitude_target(&m).is_none());
    let q = UnitQuaternion::from_euler_angles(0.5, 0.1, 1.0);
    let m = SET_ATTITUDE_TARGET_DATA {
        q: [q.w as f32, q.i as f32, q.j as f32, q.k as f32],
        thrust: f32::NAN,
        type_mask: AttitudeTargetTypemask::from_bits_truncate(7),
        ..SET_ATTITUDE_TARGET_DATA::default()
    };
    assert!(attitude_target(&m).is_none());
    let ok = SET_ATTITUDE_TARGET_DATA { thrust: 0.5, ..m };
    let t = attitude_target(&ok).expect("attitude");
    let (r, p, y) = t.attitude.expect("attitude").euler_angles();
    assert_relative_eq!(r, 0.5, epsilon = 1e-6);
    assert_relative_eq!(p, 0.1, epsilon = 1e-6);
    assert_relative_eq!(y, 1.0, epsilon = 1e-6);
    assert!(t.rates_frd_radps.is_none());
}

#[test]
fn global_setpoint_frames() {
    let f = frame();
    let target = f.to_geo(&Vector3::new(300.0, -400.0, 0.0));
    let base = SET_POSITION_TARGET_GLOBAL_INT_DATA {
        lat_int: (target.lat_deg * 1e7).round() as i32,
        lon_int: (target.lon_deg * 1e7).round() as i32,
        alt: 50.0,
        type_mask: PositionTargetTypemask::from_bits_truncate(0b1111_1111_1000),
        coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        ..SET_POSITION_TARGET_GLOBAL_INT_DATA::default()
    };
    let sp = global_setpoint(&base, &f, 0.0).expect("relative");
    assert!((sp.pos_ned_m[0].unwrap() - 300.0).abs() < 0.05);
    assert!((sp.pos_ned_m[1].unwrap() + 400.0).abs() < 0.05);
    assert_relative_eq!(sp.pos_ned_m[2].unwrap(), -50.0, epsilon = 1e-9);
    assert!(sp.vel_ned_mps.iter().all(Option::is_none));
    let amsl = SET_POSITION_TARGET_GLOBAL_INT_DATA {
        alt: 538.0,
        coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_INT,
        ..base
    };
    let z = global_setpoint(&amsl, &f, 0.0).unwrap().pos_ned_m[2].unwrap();
    // 50 m above home, less the curvature drop at 500 m (2 cm).
    assert!((z + 50.0).abs() < 0.05, "{z}");
    let terrain = SET_POSITION_TARGET_GLOBAL_INT_DATA {
        coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
        ..base
    };
    assert_relative_eq!(
        global_setpoint(&terrain, &f, 0.0).unwrap().pos_ned_m[2].unwrap(),
        -50.0
    );
    let bad = SET_POSITION_TARGET_GLOBAL_INT_DATA {
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
        ..base
    };
    assert!(global_setpoint(&bad, &f, 0.0).is_none());
    let nan = SET_POSITION_TARGET_GLOBAL_INT_DATA {
        alt: f32::NAN,
        ..base
    };
    assert!(global_setpoint(&nan, &f, 0.0).is_none());
}

#[test]
fn reposition_and_change_speed() {
    let f = frame();
    let here = Vector3::new(10.0, 20.0, -30.0);
    let g = f.to_geo(&Vector3::new(100.0, 0.0, 0.0));
    let c = reposition(
        [-1.0, 0.0, 0.0, f32::NAN, 0.0, 0.0, 40.0],
        Some((
            MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            (g.lat_deg * 1e7).round() as i32,
            (g.lon_deg * 1e7).round() as i32,
            40.0,
        )),
        &f,
        0.0,
        here,
    )
    .expect("reposition");
    let Command::Reposition { pos_ned_m, yaw_rad } = c else {
        panic!("{c:?}")
    };
    assert!((pos_ned_m.x - 100.0).abs() < 0.05 && pos_ned_m.y.abs() < 0.05);
    assert_relative_eq!(pos_ned_m.z, -40.0);
    assert!(yaw_rad.is_none());
    // COMMAND_LONG, NaN position and altitude: stay here, new yaw.
    let c = reposition(
        [-1.0, 0.0, 0.0, 1.5, f32::NAN, f32::NAN, f32::NAN],
        None,
        &f,
        0.0,
        here,
    )
    .unwrap();
    assert_eq!(
        c,
        Command::Reposition {
            pos_ned_m: here,
            yaw_rad: Some(1.5)
        }
    );
    assert_eq!(
        change_speed([1.0, 18.0, -1.0, 0.0, 0.0, 0.0, 0.0]),
        SpeedRequest::Change(Command::ChangeSpeed {
            speed_mps: Some(18.0)
        })
    );
    assert_eq!(
        change_speed([1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        SpeedRequest::NoChange
    );
    assert_eq!(
        change_speed([1.0, f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]),
        SpeedRequest::Invalid
    );
}

#[test]
fn px4_reads_a_command_int_z_as_amsl_whatever_the_frame() {
    let f = frame();
    let rel = MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT_INT;
    // MAVSDK's do_orbit: AMSL in the relative frame.
    assert_eq!(
        px4_command_int_frame(Some((rel, 1, 2, 498.0)), &f),
        Some((MavFrame::MAV_FRAME_GLOBAL_INT, 1, 2, 498.0))
    );
    // Below home's AMSL altitude it can only be relative.
    assert_eq!(
        px4_command_int_frame(Some((rel, 1, 2, 10.0)), &f),
        Some((rel, 1, 2, 10.0))
    );
    assert_eq!(px4_command_int_frame(None, &f), None);
    let here = Vector3::new(0.0, 0.0, -5.0);
    let Some(Command::Orbit(o)) = orbit(
        [10.0, 2.0, 0.0, f32::NAN, 0.0, 0.0, 498.0],
        px4_command_int_frame(Some((rel, 0, 0, 498.0)), &f),
        &f,
        0.0,
        here,
    ) else {
        panic!("orbit")
    };
    assert!((o.centre_ned_m.z + 10.0).abs() < 0.01, "{o:?}");
}

#[test]
fn condition_yaw_absolute_relative_and_refused() {
    let abs = |p: [f32; 7], now: f64| match condition_yaw(p, now) {
        Some(Command::Heading { yaw_rad }) => Some(yaw_rad),
        _ => None,
    };
    assert_relative_eq!(
        abs([90.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], 0.3).unwrap(),
        std::f64::consts::FRAC_PI_2,
        epsilon = 1e-9
    );
    assert_relative_eq!(
        abs([30.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0], 0.0).unwrap(),
        -30f64.to_radians(),
        epsilon = 1e-6
    );
    assert!(abs([400.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0], 0.0).is_none());
    assert!(abs([10.0, 0.0, 1.0, 0.5, 0.0, 0.0, 0.0], 0.0).is_none());
    assert_eq!(
        change_speed([2.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0]),
        SpeedRequest::NoChange,
        "a climb speed leaves the cruise speed"
    );
}

#[test]
fn manual_control_ranges() {
    let m = |x: i16, y: i16, z: i16, r: i16| MANUAL_CONTROL_DATA {
        x,
        y,
        z,
        r,
        ..MANUAL_CONTROL_DATA::DEFAULT
    };
    assert_eq!(
        manual_control(&m(1000, -500, 500, 250)),
        Some(Command::Sticks {
            roll: -0.5,
            pitch: 1.0,
            throttle: 0.5,
            yaw: 0.25
        })
    );
    // Unused axes are centred.
    assert_eq!(
        manual_control(&m(i16::MAX, i16::MAX, i16::MAX, i16::MAX)),
        Some(Command::Sticks {
            roll: 0.0,
            pitch: 0.0,
            throttle: 0.5,
            yaw: 0.0
        })
    );
    for bad in [
        m(1001, 0, 500, 0),
        m(0, -1001, 500, 0),
        m(0, 0, -1, 0),
        m(0, 0, 1001, 0),
        m(0, 0, 500, i16::MIN),
    ] {
        assert_eq!(manual_control(&bad), None);
    }
}
