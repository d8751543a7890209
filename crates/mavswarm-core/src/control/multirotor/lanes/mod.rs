//! The attitude and rate loops and the mixer of several multirotors at
//! once: [`MultirotorController::update_inner`] for up to [`LANES`]
//! controllers side by side, one vehicle per lane, so that the quaternion
//! work of the attitude loop, the rate PIDs and the allocation run as
//! vector operations across vehicles.
//!
//! Each lane goes through exactly the operations of the scalar path, in
//! the same order: both sides of a branch are computed and the lane's own
//! side is selected, and what only some lanes need (`asin` and `sin` of a
//! heading error that is not tiny, a saturated mix) runs for those lanes
//! alone on the scalar code. A vehicle's command, integrators and
//! throttle are therefore those of [`MultirotorController::update_inner`]
//! bit for bit, whatever its neighbours (a test checks this).
//!
//! The lanes are one AVX register of four `f64` (`x4`), the kernel is
//! compiled for AVX and runs when the CPU has it; elsewhere, and for a
//! lone job, each job runs on the scalar path. The controllers' constants
//! (gains, limits, the allocation) stay in [`InnerLanes`] between blocks,
//! numbered so that a lane loads them only when it held another
//! controller's.

use super::*;
use crate::model::lanes::{LANES, intern};

#[cfg(target_arch = "x86_64")]
mod kernel;
#[cfg(target_arch = "x86_64")]
mod x4;

// The kernel's lanes are written out for four (one AVX register of f64).
const _: () = assert!(LANES == 4);

/// One controller's inner tick for [`InnerBlock`]: the controller, the
/// state it reads (attitude and rates) and the tick's length; the command
/// goes to `cmd`.
pub(crate) struct InnerJob<'a> {
    /// The controller (its rate integrators, countdown and throttle move).
    pub(crate) ctrl: &'a mut MultirotorController,
    /// The state before this tick's physics.
    pub(crate) state: &'a RigidBodyState,
    /// The controller period, s.
    pub(crate) dt_s: Real,
    /// Where the rotor command goes.
    pub(crate) cmd: &'a mut RotorCommand,
}

impl MultirotorController {
    /// Which lane kernel the controller's inner tick can take: `Some(true)`
    /// up to four rotors, `Some(false)` more, `None` the scalar path only
    /// (a non-diagonal inertia or a failed rotor, which take the generic
    /// mixer).
    pub(crate) fn inner_lane_class(&self) -> Option<bool> {
        (self.principal_inertia.is_some() && self.mixer.failed() == 0).then_some(self.n <= 4)
    }
}

/// Up to [`LANES`] inner ticks of one
/// [`MultirotorController::inner_lane_class`], run together.
pub(crate) struct InnerBlock<'a> {
    jobs: [Option<InnerJob<'a>>; LANES],
    len: usize,
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    small: bool,
}

impl<'a> InnerBlock<'a> {
    /// An empty block of the class `small` (up to four rotors, or more).
    pub(crate) fn new(small: bool) -> Self {
        Self {
            jobs: Default::default(),
            len: 0,
            small,
        }
    }

    /// Adds a job.
    ///
    /// # Panics
    /// When the block is full (or, in debug builds, the job's controller
    /// is of another class).
    pub(crate) fn push(&mut self, job: InnerJob<'a>) {
        debug_assert_eq!(job.ctrl.inner_lane_class(), Some(self.small));
        assert!(self.len < LANES, "inner block is full");
        self.jobs[self.len] = Some(job);
        self.len += 1;
    }

    /// Runs every job ([`MultirotorController::update_inner`] of each, a
    /// lone one on the scalar path) with the constants `lanes` holds, and
    /// empties the block.
    #[cfg_attr(not(target_arch = "x86_64"), allow(unused_variables))]
    pub(crate) fn run(&mut self, lanes: &mut InnerLanes) {
        let jobs = &mut self.jobs[..self.len];
        #[cfg(target_arch = "x86_64")]
        if jobs.len() > 1 && std::arch::is_x86_feature_detected!("avx") {
            // SAFETY: the CPU has AVX.
            unsafe {
                if self.small {
                    kernel::kernel::<4>(jobs, &mut lanes.small);
                } else {
                    kernel::kernel::<MAX_ROTORS>(jobs, &mut lanes.large);
                }
            }
            self.jobs = Default::default();
            self.len = 0;
            return;
        }
        for j in jobs.iter_mut().filter_map(Option::take) {
            *j.cmd = j.ctrl.update_inner(j.state, j.dt_s);
        }
        self.len = 0;
    }
}

/// Where each constant of a controller's inner loops sits in its lane
/// form ([`MultirotorController::lane_consts`]).
mod k {
    use crate::model::multirotor::MAX_ROTORS;
    /// Collective thrust limit, N (rotor count · largest rotor thrust).
    pub(super) const THRUST_MAX: usize = 0;
    pub(super) const THROTTLE_PER_N: usize = 1;
    pub(super) const YAW_W: usize = 2;
    pub(super) const RP_P: usize = 3;
    pub(super) const YAW_GAIN: usize = 4;
    pub(super) const RP_MAX: usize = 5;
    pub(super) const YAW_MAX: usize = 6;
    /// The rotor count (as a number).
    pub(super) const ROTORS: usize = 7;
    /// Rate PID gains and limits, three axes each.
    pub(super) const KP: usize = 8;
    pub(super) const KI: usize = 11;
    pub(super) const KD: usize = 14;
    pub(super) const I_LIMIT: usize = 17;
    pub(super) const OUT_LIMIT: usize = 20;
    /// The principal inertia, three axes.
    pub(super) const INERTIA: usize = 23;
    pub(super) const T_MIN: usize = 26;
    pub(super) const T_MAX: usize = 27;
    pub(super) const K_T_INV: usize = 28;
    pub(super) const SPEED_MIN: usize = 29;
    pub(super) const SPEED_MAX: usize = 30;
    /// The allocation's columns, rotor by rotor: `COLS + 4 · rotor + column`.
    pub(super) const COLS: usize = 31;
    /// How many.
    pub(super) const COUNT: usize = COLS + 4 * MAX_ROTORS;
}

impl MultirotorController {
    /// The constants of the inner loops in their lane form (see [`k`]):
    /// what a lane of [`InnerLanes`] holds for this controller.
    fn lane_consts(&self) -> [Real; k::COUNT] {
        let mut v = [0.0; k::COUNT];
        v[k::THRUST_MAX] = self.n as Real * self.t_max;
        v[k::THROTTLE_PER_N] = self.throttle_per_n;
        v[k::YAW_W] = self.yaw_w;
        v[k::RP_P] = self.att_p.0;
        v[k::YAW_GAIN] = self.yaw_gain;
        v[k::RP_MAX] = self.rate_rp_max_radps;
        v[k::YAW_MAX] = self.rate_yaw_max_radps;
        v[k::ROTORS] = self.n as Real;
        let p = &self.rate_pids;
        for a in 0..3 {
            v[k::KP + a] = p.kp[a];
            v[k::KI + a] = p.ki[a];
            v[k::KD + a] = p.kd[a];
            v[k::I_LIMIT + a] = p.i_limit[a];
            v[k::OUT_LIMIT + a] = p.out_limit[a];
            v[k::INERTIA + a] = self.principal_inertia.map_or(0.0, |i| i[a]);
        }
        v[k::T_MIN] = self.t_min;
        v[k::T_MAX] = self.t_max;
        v[k::K_T_INV] = self.k_t_inv;
        v[k::SPEED_MIN] = self.speed_min;
        v[k::SPEED_MAX] = self.speed_max;
        let cols = self.mixer.pinv_columns();
        for r in 0..MAX_ROTORS {
            for (c, col) in cols.iter().enumerate() {
                v[k::COLS + 4 * r + c] = col[r];
            }
        }
        v
    }

    /// Numbers the inner loops' constants ([`intern`]): call whenever
    /// the gains, the airframe or the allocation change.
    pub(super) fn refresh_lane_id(&mut self) {
        static SEEN: std::sync::Mutex<Vec<Vec<u64>>> = std::sync::Mutex::new(Vec::new());
        self.lane_id = intern(&SEEN, self.lane_consts().map(Real::to_bits).to_vec());
    }
}

/// The constants of the controllers in the lanes of a kernel, row by row,
/// kept between blocks: a lane is loaded only when it held another
/// controller's constants (by [`MultirotorController::refresh_lane_id`]'s
/// number; 0, not numbered, always loads).
#[derive(Debug, Clone)]
struct ConstLanes {
    rows: [[Real; LANES]; k::COUNT],
    loaded: [u32; LANES],
}

impl Default for ConstLanes {
    fn default() -> Self {
        Self {
            rows: [[0.0; LANES]; k::COUNT],
            loaded: [0; LANES],
        }
    }
}

impl ConstLanes {
    /// Holds the constants of `ctrls[l]` in lane `l`.
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    #[inline(always)]
    fn load(&mut self, ctrls: &[&MultirotorController; LANES]) {
        for (l, c) in ctrls.iter().enumerate() {
            if c.lane_id == 0 || self.loaded[l] != c.lane_id {
                for (row, v) in self.rows.iter_mut().zip(c.lane_consts()) {
                    row[l] = v;
                }
                self.loaded[l] = c.lane_id;
            }
        }
    }
}

/// What the inner loops' lanes keep between blocks (the constants of the
/// controllers they held, per kernel): scratch space of the world's
/// stepping, which changes no result.
#[derive(Debug, Clone, Default)]
pub(crate) struct InnerLanes {
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    small: ConstLanes,
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    large: ConstLanes,
}
