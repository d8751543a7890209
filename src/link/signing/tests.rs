//! Tests of message signing: keys, verdicts, the replay window, streams
//! shared by both links, and SETUP_SIGNING.

use super::*;
use crate::link::dialect::HEARTBEAT_DATA;

fn sys(id: u8) -> SystemId {
    SystemId::new(id).expect("a vehicle's system ID")
}

#[test]
fn hex_keys() {
    let k = SigningKey::from_hex(&"0a".repeat(32)).unwrap();
    assert_eq!(k.bytes(), &[10u8; 32]);
    assert!(SigningKey::from_hex("abc").is_err());
    assert!(SigningKey::from_hex(&"zz".repeat(32)).is_err());
    assert!(SigningKey::new([0; 32]).is_zero());
    assert_eq!(format!("{k:?}"), "SigningKey(..)");
}

#[test]
fn setup_policy() {
    let local: SocketAddr = "127.0.0.1:5000".parse().unwrap();
    let remote: SocketAddr = "192.0.2.1:5000".parse().unwrap();
    let v = VehicleSigning::new(sys(3), SigningPolicy::default());
    let mut s = SETUP_SIGNING_DATA {
        target_system: 3,
        secret_key: [7; 32],
        ..SETUP_SIGNING_DATA::default()
    };
    assert_eq!(v.setup(&s, remote, false), SetupOutcome::Refused);
    s.target_system = 4;
    assert_eq!(v.setup(&s, local, false), SetupOutcome::Refused);
    s.target_system = 3;
    assert_eq!(v.setup(&s, local, false), SetupOutcome::Applied);
    assert_eq!(v.mode(), SigningMode::Optional);
    // Now only a signed one may change it.
    s.secret_key = [0; 32];
    assert_eq!(v.setup(&s, local, false), SetupOutcome::Refused);
    assert_eq!(v.setup(&s, local, true), SetupOutcome::Applied);
    assert_eq!(v.mode(), SigningMode::Off);
    let req = VehicleSigning::new(
        sys(3),
        SigningPolicy {
            key: Some(SigningKey::new([1; 32])),
            require: true,
        },
    );
    assert_eq!(req.setup(&s, local, true), SetupOutcome::Refused);
    assert_eq!(req.mode(), SigningMode::Required);
}

#[test]
fn signed_round_trip_and_wrong_key() {
    let policy = |b: u8| SigningPolicy {
        key: Some(SigningKey::new([b; 32])),
        require: true,
    };
    let a = VehicleSigning::new(sys(1), policy(1));
    let b = VehicleSigning::new(sys(1), policy(1));
    let wrong = VehicleSigning::new(sys(1), policy(2));
    let mut buf = Vec::new();
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
    a.encode_append(LinkIndex::GCS, &mut buf, MavHeader::default(), &hb);
    assert_eq!(buf.len(), 34);
    let raw = mavlink::MavlinkReader::new(&buf[..])
        .read_any_raw_message::<MavMessage>()
        .unwrap();
    assert_eq!(
        wrong.checker(LinkIndex::GCS).check(&raw),
        Verdict::BadSignature
    );
    assert_eq!(
        b.checker(LinkIndex::GCS).check(&raw),
        Verdict::Accept { signed: true }
    );
    // The same frame again is a replay.
    assert_eq!(b.checker(LinkIndex::GCS).check(&raw), Verdict::BadSignature);
    let off = VehicleSigning::new(sys(1), SigningPolicy::default());
    buf.clear();
    off.encode_append(LinkIndex::GCS, &mut buf, MavHeader::default(), &hb);
    assert_eq!(buf.len(), 21);
    let raw = mavlink::MavlinkReader::new(&buf[..])
        .read_any_raw_message::<MavMessage>()
        .unwrap();
    assert_eq!(b.checker(LinkIndex::GCS).check(&raw), Verdict::Unsigned);
    let optional = VehicleSigning::new(
        sys(1),
        SigningPolicy {
            key: Some(SigningKey::new([1; 32])),
            require: false,
        },
    );
    assert_eq!(
        optional.checker(LinkIndex::API).check(&raw),
        Verdict::Accept { signed: false }
    );
}

/// A fixed wall clock for the vehicle under test (2025, in 10 µs units).
const NOW: u64 = 31_500_000_000_000;
fn at_now() -> u64 {
    NOW
}
fn two_minutes_ahead() -> u64 {
    NOW + 120 * TICKS_PER_S
}
fn end_of_time() -> u64 {
    TIMESTAMP_MAX - 2
}

fn keyed(clock: fn() -> u64) -> Arc<VehicleSigning> {
    VehicleSigning::with_clock(
        sys(1),
        SigningPolicy {
            key: Some(SigningKey::new([1; 32])),
            require: true,
        },
        clock,
    )
}

fn frame(from: &VehicleSigning, link: LinkIndex) -> (Vec<u8>, MAVLinkMessageRaw) {
    let mut buf = Vec::new();
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
    from.encode_append(link, &mut buf, MavHeader::default(), &hb);
    let raw = mavlink::MavlinkReader::new(&buf[..])
        .read_any_raw_message::<MavMessage>()
        .unwrap();
    (buf, raw)
}

fn timestamp(raw: &MAVLinkMessageRaw) -> u64 {
    match raw {
        MAVLinkMessageRaw::V2(v2) => v2.signature_timestamp(),
        MAVLinkMessageRaw::V1(_) => panic!("not MAVLink 2"),
    }
}

#[test]
fn a_frame_accepted_on_one_link_is_a_replay_on_the_other() {
    let gcs = keyed(at_now);
    let v = keyed(at_now);
    let (_, raw) = frame(&gcs, LinkIndex::GCS);
    assert_eq!(
        v.checker(LinkIndex::GCS).check(&raw),
        Verdict::Accept { signed: true }
    );
    assert_eq!(v.checker(LinkIndex::API).check(&raw), Verdict::BadSignature);
    assert_eq!(v.checker(LinkIndex::GCS).check(&raw), Verdict::BadSignature);
    // The next frame of the stream is fine on either link.
    let (_, next) = frame(&gcs, LinkIndex::GCS);
    assert_eq!(
        v.checker(LinkIndex::API).check(&next),
        Verdict::Accept { signed: true }
    );
}

#[test]
fn setup_signing_with_the_same_key_keeps_the_replay_state() {
    let gcs = keyed(at_now);
    let v = keyed(at_now);
    let (_, raw) = frame(&gcs, LinkIndex::GCS);
    assert_eq!(
        v.checker(LinkIndex::GCS).check(&raw),
        Verdict::Accept { signed: true }
    );
    let s = SETUP_SIGNING_DATA {
        target_system: 1,
        secret_key: [1; 32],
        ..SETUP_SIGNING_DATA::default()
    };
    let local: SocketAddr = "127.0.0.1:5000".parse().unwrap();
    assert_eq!(v.setup(&s, local, true), SetupOutcome::Applied);
    assert_eq!(v.checker(LinkIndex::GCS).check(&raw), Verdict::BadSignature);
    // A new key starts anew (the old frame does not verify under it).
    let s2 = SETUP_SIGNING_DATA {
        secret_key: [2; 32],
        ..s
    };
    assert_eq!(v.setup(&s2, local, true), SetupOutcome::Applied);
    assert_eq!(v.checker(LinkIndex::GCS).check(&raw), Verdict::BadSignature);
}

#[test]
fn a_future_timestamp_is_refused_and_does_not_lock_out_a_correct_peer() {
    let liar = keyed(two_minutes_ahead);
    let honest = keyed(at_now);
    let v = keyed(at_now);
    let (_, future) = frame(&liar, LinkIndex::GCS);
    assert_eq!(
        v.checker(LinkIndex::GCS).check(&future),
        Verdict::BadSignature
    );
    let (_, ok) = frame(&honest, LinkIndex::GCS);
    assert_eq!(
        v.checker(LinkIndex::GCS).check(&ok),
        Verdict::Accept { signed: true }
    );
    // Within the window is accepted, and still does not move the
    // vehicle's own clock.
    let (_, mut near) = frame(&honest, LinkIndex::GCS);
    if let MAVLinkMessageRaw::V2(v2) = &mut near {
        let ts = (NOW + 30 * TICKS_PER_S).to_le_bytes();
        v2.signature_timestamp_bytes_mut().copy_from_slice(&ts[..6]);
        let mut sig = [0u8; 6];
        v2.calculate_signature(&[1; 32], &mut sig);
        v2.signature_value_mut().copy_from_slice(&sig);
    }
    assert_eq!(
        v.checker(LinkIndex::GCS).check(&near),
        Verdict::Accept { signed: true }
    );
    let (_, out) = frame(&v, LinkIndex::GCS);
    assert!(timestamp(&out) <= NOW + 1, "{}", timestamp(&out));
    // A new stream (another link ID) with a correct clock still gets in.
    let (_, other) = frame(&honest, LinkIndex::API);
    assert_eq!(
        v.checker(LinkIndex::GCS).check(&other),
        Verdict::Accept { signed: true }
    );
}

#[test]
fn outgoing_timestamps_rise_across_keys_and_never_wrap() {
    let v = keyed(end_of_time);
    let mut last = 0;
    for i in 0..10 {
        if i == 5 {
            let s = SETUP_SIGNING_DATA {
                target_system: 1,
                secret_key: [3; 32],
                ..SETUP_SIGNING_DATA::default()
            };
            assert_eq!(
                v.setup(&s, "127.0.0.1:1".parse().unwrap(), true),
                SetupOutcome::Applied
            );
        }
        let (_, raw) = frame(&v, LinkIndex::ALL[i % 2]);
        let ts = timestamp(&raw);
        assert!(ts >= last && ts <= TIMESTAMP_MAX, "{ts} after {last}");
        assert!(ts >= TIMESTAMP_MAX - 2, "wrapped to {ts}");
        last = ts;
    }
    let mut raw_frame = Vec::new();
    mavlink::write_v2_msg(
        &mut raw_frame,
        MavHeader::default(),
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
    )
    .unwrap();
    v.sign_raw(LinkIndex::GCS, &mut raw_frame, 50);
    let raw = mavlink::MavlinkReader::new(&raw_frame[..])
        .read_any_raw_message::<MavMessage>()
        .unwrap();
    assert_eq!(timestamp(&raw), TIMESTAMP_MAX);
}
