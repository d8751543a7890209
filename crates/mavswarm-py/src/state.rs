//! The rows of `World.state_bytes`: one packed row per vehicle in the
//! layout of `mavswarm.world.STATE_DTYPE` (numpy), written in one pass.

use mavswarm::math::Real;
use mavswarm::model::rigid_body::VelSample;
use mavswarm::record::truth::{landed_name, mode_name};
use mavswarm::vehicle::Agent;

/// Bytes of one row of [`World::state_bytes`]; `python/mavswarm/world.py`
/// builds the numpy dtype of the same layout and checks this size.
pub(crate) const ROW_BYTES: usize =
    1 + 4 * KIND_CHARS + 8 * 16 + 1 + 4 * MODE_CHARS + 4 * LANDED_CHARS + 8;
/// Characters of the `kind` field (numpy `U10`).
pub(crate) const KIND_CHARS: usize = 10;
/// Characters of the `mode` field (numpy `U16`).
pub(crate) const MODE_CHARS: usize = 16;
/// Characters of the `landed` field (numpy `U9`).
pub(crate) const LANDED_CHARS: usize = 9;

/// Appends `s` as `chars` UCS-4 code points (numpy's `U` fields), cut or
/// padded with NULs.
fn put_ucs4(out: &mut Vec<u8>, s: &str, chars: usize) {
    let mut n = 0;
    for c in s.chars().take(chars) {
        out.extend_from_slice(&u32::from(c).to_le_bytes());
        n += 1;
    }
    out.resize(out.len() + 4 * (chars - n), 0);
}

/// The UCS-4 encodings of the names rows carry (a few dozen static
/// strings), kept once encoded: a row copies them instead of encoding them.
/// Each field remembers its last name, which the next row mostly repeats.
#[derive(Default)]
pub(crate) struct Names {
    encoded: Vec<(NameKey, Box<[u8]>)>,
    last: [Option<usize>; 3],
}

/// A name's address and field width.
type NameKey = (usize, usize);

impl Names {
    /// Writes `s` into `out` (exactly `4 * chars` bytes) as field `field`
    /// (0: kind, 1: mode, 2: landed) encodes it.
    #[inline]
    fn put(&mut self, out: &mut [u8], field: usize, s: &'static str, chars: usize) {
        let key = (s.as_ptr() as usize, chars);
        let hit = match self.last[field] {
            Some(i) if self.encoded[i].0 == key => i,
            _ => {
                let i = match self.encoded.iter().position(|(k, _)| *k == key) {
                    Some(i) => i,
                    None => {
                        let mut b = Vec::with_capacity(4 * chars);
                        put_ucs4(&mut b, s, chars);
                        self.encoded.push((key, b.into_boxed_slice()));
                        self.encoded.len() - 1
                    }
                };
                self.last[field] = Some(i);
                i
            }
        };
        out.copy_from_slice(&self.encoded[hit].1);
    }
}

/// Writes into a row, field after field.
struct RowWriter<'a> {
    row: &'a mut [u8],
    at: usize,
}

impl RowWriter<'_> {
    #[inline]
    fn take(&mut self, n: usize) -> &mut [u8] {
        let s = &mut self.row[self.at..self.at + n];
        self.at += n;
        s
    }

    #[inline]
    fn f64s(&mut self, xs: &[Real]) {
        for (c, x) in self.take(8 * xs.len()).chunks_exact_mut(8).zip(xs) {
            c.copy_from_slice(&x.to_le_bytes());
        }
    }
}

/// Writes one row of `a` into `row` (exactly [`ROW_BYTES`] bytes).
pub(crate) fn put_row(row: &mut [u8], names: &mut Names, sysid: u8, a: &Agent, estimate: bool) {
    let mut w = RowWriter { row, at: 0 };
    w.take(1)[0] = sysid;
    names.put(w.take(4 * KIND_CHARS), 0, a.kind().name(), KIND_CHARS);
    let pos = if estimate {
        a.estimate_pos_ned_m()
    } else {
        a.pos_ned_m()
    };
    let q = a.attitude();
    let (r, p, y) = q.euler_angles();
    w.f64s(pos.as_slice());
    // The NED velocity with the attitude already normalised (the bits of
    // `Agent::vel_ned_mps`, one normalisation fewer).
    let vel = match a.vel_sample() {
        VelSample::Body { vel_frd_mps, .. } => q * vel_frd_mps,
        VelSample::Ned(v) => v,
    };
    w.f64s(vel.as_slice());
    w.f64s(&[q.w, q.i, q.j, q.k]);
    w.f64s(&[r.to_degrees(), p.to_degrees(), y.to_degrees()]);
    w.f64s(a.rates_frd_radps().as_slice());
    w.take(1)[0] = u8::from(a.armed());
    names.put(w.take(4 * MODE_CHARS), 1, mode_name(a.mode()), MODE_CHARS);
    names.put(
        w.take(4 * LANDED_CHARS),
        2,
        landed_name(a.landed_state()),
        LANDED_CHARS,
    );
    w.f64s(&[a.battery().soc()]);
    debug_assert_eq!(w.at, ROW_BYTES);
}
