//! The rows of `World.state_bytes`: one packed row per vehicle in the
//! layout of `mavswarm.world.STATE_DTYPE` (numpy).
//!
//! The rows live in a buffer the world keeps ([`StateRows`]): each call
//! writes the numbers of every row into it, and the three names (kind,
//! mode, landed state: 140 of a row's 278 bytes, as numpy's UCS-4) only
//! where they changed since the last call; the caller then copies the
//! buffer into a new bytes object, which the returned array owns. The
//! attitude, the NED velocity and the Euler angles are computed four rows
//! at a time ([`crate::attitude`]).

use wide::f64x4;

use mavswarm::math::Real;
use mavswarm::model::rigid_body::VelSample;
use mavswarm::record::truth::{landed_name, mode_name};
use mavswarm::vehicle::{Agent, FlightMode, LandedState, VehicleKind};

use crate::attitude::{euler_x4, normalize_x4, rotate_x4};

/// Bytes of one row of `World::state_bytes`; `python/mavswarm/world.py`
/// builds the numpy dtype of the same layout and checks this size.
pub(crate) const ROW_BYTES: usize = LANDED + 4 * LANDED_CHARS + 8;
/// Characters of the `kind` field (numpy `U10`).
const KIND_CHARS: usize = 10;
/// Characters of the `mode` field (numpy `U16`).
const MODE_CHARS: usize = 16;
/// Characters of the `landed` field (numpy `U9`).
const LANDED_CHARS: usize = 9;

// Byte offsets of the fields in a row (packed, in dtype order).
const KIND: usize = 1;
const POS: usize = KIND + 4 * KIND_CHARS;
const VEL: usize = POS + 24;
const QUAT: usize = VEL + 24;
const EULER: usize = QUAT + 32;
const RATES: usize = EULER + 24;
const ARMED: usize = RATES + 24;
const MODE: usize = ARMED + 1;
const LANDED: usize = MODE + 4 * MODE_CHARS;
const SOC: usize = LANDED + 4 * LANDED_CHARS;

/// One row.
type Row = [u8; ROW_BYTES];

/// What the names a row of the buffer holds stand for (kind, mode, landed
/// state), or `None` before the row was first written.
type RowNames = Option<(VehicleKind, FlightMode, LandedState)>;

/// The state rows of a world, kept between calls (see the module doc).
#[derive(Default)]
pub(crate) struct StateRows {
    rows: Vec<Row>,
    names: Vec<RowNames>,
}

impl StateRows {
    /// Writes the rows of `agents` (with their `sysids`), the truth or with
    /// `estimate` the estimated position, and returns them as bytes.
    pub(crate) fn fill(&mut self, agents: &[Agent], sysids: &[u8], estimate: bool) -> &[u8] {
        let n = agents.len();
        if self.rows.len() != n {
            self.rows = vec![[0; ROW_BYTES]; n];
            self.names = vec![None; n];
        }
        let groups = self.rows.chunks_mut(4).zip(self.names.chunks_mut(4));
        for (k, (rows, names)) in groups.enumerate() {
            // The lanes past the last row: the identity, at rest.
            let mut att = Attitudes::default();
            for (j, (row, row_names)) in rows.iter_mut().zip(names.iter_mut()).enumerate() {
                let i = 4 * k + j;
                put_row(row, row_names, sysids[i], &agents[i], estimate, &mut att, j);
            }
            let raw = att.quat.map(f64x4::new);
            let vel = att.vel.map(f64x4::new);
            let body = f64x4::new(att.body_frame);
            let q = normalize_x4(raw);
            let q = [0, 1, 2, 3].map(|c| body.blend(q[c], raw[c]));
            let rotated = rotate_x4(q, vel);
            let vel = [0, 1, 2].map(|c| body.blend(rotated[c], vel[c]).to_array());
            let euler = euler_x4(q[0], q[1], q[2], q[3]).map(|a| a.to_array());
            let q = q.map(|c| c.to_array());
            for (j, row) in rows.iter_mut().enumerate() {
                put_f64s(row, VEL, [vel[0][j], vel[1][j], vel[2][j]]);
                put_f64s(row, QUAT, [q[0][j], q[1][j], q[2][j], q[3][j]]);
                put_f64s(
                    row,
                    EULER,
                    [euler[0][j], euler[1][j], euler[2][j]].map(Real::to_degrees),
                );
            }
        }
        self.rows.as_flattened()
    }
}

/// The attitudes of four rows, component by component and lane by lane,
/// and their velocities: in FRD with the quaternion as the body stores it
/// (`body_frame` all ones: normalised and rotated here), or already in NED
/// with the attitude (`body_frame` 0).
struct Attitudes {
    quat: [[Real; 4]; 4],
    vel: [[Real; 4]; 3],
    body_frame: [Real; 4],
}

impl Default for Attitudes {
    fn default() -> Self {
        Self {
            quat: [[1.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]],
            vel: [[0.0; 4]; 3],
            body_frame: [0.0; 4],
        }
    }
}

/// Writes `xs` little-endian at `at`.
#[inline]
fn put_f64s<const N: usize>(row: &mut Row, at: usize, xs: [Real; N]) {
    for (k, x) in xs.into_iter().enumerate() {
        row[at + 8 * k..at + 8 * k + 8].copy_from_slice(&x.to_le_bytes());
    }
}

/// Writes `s` at `at` as `chars` UCS-4 code points (numpy's `U` fields),
/// cut or padded with NULs.
fn put_ucs4(row: &mut Row, at: usize, s: &str, chars: usize) {
    let field = &mut row[at..at + 4 * chars];
    field.fill(0);
    for (c, out) in s.chars().zip(field.chunks_exact_mut(4)) {
        out.copy_from_slice(&u32::from(c).to_le_bytes());
    }
}

/// Writes the fields of `a` into `row` but the attitude, the velocity and
/// the Euler angles, which go into lane `j` of `att`. The names are
/// written only when they differ from `names`, the ones the row holds.
#[inline]
fn put_row(
    row: &mut Row,
    names: &mut RowNames,
    sysid: u8,
    a: &Agent,
    estimate: bool,
    att: &mut Attitudes,
    j: usize,
) {
    row[0] = sysid;
    let pos = if estimate {
        a.estimate_pos_ned_m()
    } else {
        a.pos_ned_m()
    };
    let p = pos.as_slice();
    put_f64s(row, POS, [p[0], p[1], p[2]]);
    // The attitude and the NED velocity: the bits of `Agent::attitude` and
    // `Agent::vel_ned_mps`, from one read of the body's state (a body that
    // stores the velocity in FRD gives its quaternion with it).
    let (q, v) = match a.vel_sample() {
        VelSample::Body { quat, vel_frd_mps } => {
            att.body_frame[j] = f64::from_bits(u64::MAX);
            (quat, vel_frd_mps)
        }
        VelSample::Ned(v) => (a.attitude().into_inner(), v),
    };
    for (c, x) in [q.w, q.i, q.j, q.k].into_iter().enumerate() {
        att.quat[c][j] = x;
    }
    for (c, x) in [v.x, v.y, v.z].into_iter().enumerate() {
        att.vel[c][j] = x;
    }
    let r = a.rates_frd_radps();
    put_f64s(row, RATES, [r.x, r.y, r.z]);
    row[ARMED] = u8::from(a.armed());
    put_f64s(row, SOC, [a.battery().soc()]);
    let now = (a.kind(), a.mode(), a.landed_state());
    if *names != Some(now) {
        put_ucs4(row, KIND, now.0.name(), KIND_CHARS);
        put_ucs4(row, MODE, mode_name(now.1), MODE_CHARS);
        put_ucs4(row, LANDED, landed_name(now.2), LANDED_CHARS);
        *names = Some(now);
    }
}
