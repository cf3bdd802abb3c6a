//! Where every decision variable and parameter sits in the NLP's `x`.
//!
//! Parameters (the predicted state at contact, contact geometry, arm starts,
//! the approach step, the predicted face planes during the approach) are
//! variables fixed by equal bounds, so a re-plan changes bounds, not the
//! compiled model.

use super::config::PlannerConfig;
use super::PlannerVariant;

/// Parameter offsets inside the parameter block.
pub(crate) mod param {
    /// Object CoM at first contact, world (3).
    pub const POS: usize = 0;
    /// `R_c` row-major (9).
    pub const ROT: usize = 3;
    /// CoM velocity at first contact, world (3).
    pub const VEL: usize = 12;
    /// Angular velocity at first contact, body (3).
    pub const OMEGA: usize = 15;
    /// First arm block; each arm has [`ARM_LEN`] entries.
    pub const ARM: usize = 18;
    /// Entries per arm: contact point r, normal ν, tangents t₁ t₂, pad
    /// centre r − ρν (body), pad start position and velocity (world).
    pub const ARM_LEN: usize = 21;
    /// Offsets inside an arm block.
    pub const R: usize = 0;
    /// Inward normal ν (body).
    pub const NU: usize = 3;
    /// First tangent (body).
    pub const T1: usize = 6;
    /// Second tangent (body).
    pub const T2: usize = 9;
    /// Pad-centre point r − ρν (body).
    pub const RPAD: usize = 12;
    /// Pad start position (world).
    pub const XE0: usize = 15;
    /// Pad start velocity (world).
    pub const VE0: usize = 18;
    /// Approach time step (s).
    pub const DT_FREE: usize = ARM + 2 * ARM_LEN;
    /// Tether tension at first contact (N).
    pub const TENSION: usize = DT_FREE + 1;
    /// Object velocity at the last contact knot, world (3): zero, or the
    /// belt's velocity on the conveyor (the catch moves with the belt).
    pub const FINAL_VEL: usize = TENSION + 1;
    /// The object's half-extents grown by the pad radius, body (3): the box every
    /// pad centre stays out of during the approach.
    pub const HALF_EXTENTS: usize = FINAL_VEL + 3;
    /// First face plane of the approach: per arm and approach knot, the
    /// predicted pad-centre point, the inward world normal, the velocity of that
    /// point and the landing cap on the pad's closing speed ([`PLANE_LEN`] each).
    pub const PLANES: usize = HALF_EXTENTS + 3;
    /// Entries per approach plane: point (3), normal (3), point velocity (3),
    /// landing cap slope and offset (2).
    pub const PLANE_LEN: usize = 11;
    /// Entries per approach knot of the predicted object pose: CoM (3), rotation
    /// row-major (9), and the clearance offset (1; 0 where the object is an
    /// obstacle, large where it is not).
    pub const OBSTACLE_LEN: usize = 13;
}

/// Offsets of the variable groups (entries of `x`).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Layout {
    pub n: usize,
    pub variant: PlannerVariant,
    /// Approach intervals.
    pub nf: usize,
    /// Soft intervals (aware; the agnostic variant's contact phase is one).
    pub ns: usize,
    /// Contact intervals.
    pub nc: usize,
    pub params: usize,
    pub param_len: usize,
    /// `[arm][n − 1]`, approach knots `1..nf` (the last is at contact).
    pub pad_x: [Vec<usize>; 2],
    /// `[arm][n − 1]`, approach knots `1..=nf` (`nf`: pre-impact velocity).
    pub pad_v: [Vec<usize>; 2],
    /// `[j − 1]`, contact knots `1..nc` (12 each).
    pub state: Vec<usize>,
    /// Final pose and body angular velocity (9; the velocity is the
    /// [`param::FINAL_VEL`] parameter).
    pub final_pose: usize,
    /// Time step per contact phase.
    pub dt: Vec<usize>,
    /// `[arm][j]`, contact knots `0..=nc`: `(F_N, f₁, f₂)`.
    pub force: [Vec<Option<usize>>; 2],
    /// `[arm][j]`: `Ḟ_N` (aware).
    pub rate: [Vec<Option<usize>>; 2],
    /// `[arm][mode]` (aware).
    pub alpha: [[Option<usize>; 2]; 2],
    /// `[arm][mode]` (aware).
    pub target: [[Option<usize>; 2]; 2],
    /// `[j]` tether tension (tether only; `j = 0` is a parameter).
    pub tension: Vec<Option<usize>>,
    /// `[arm][n − 1]`, approach knots `1..nf`: slack of the landing cap (aware).
    pub landing_slack: [Vec<usize>; 2],
    /// Bounds of every entry.
    pub lower: Vec<f64>,
    /// Bounds of every entry.
    pub upper: Vec<f64>,
    /// Block names and ranges, in order.
    pub blocks: Vec<(String, usize, usize)>,
}

struct Alloc {
    n: usize,
    lower: Vec<f64>,
    upper: Vec<f64>,
    blocks: Vec<(String, usize, usize)>,
}

impl Alloc {
    fn take(&mut self, name: String, len: usize, lo: f64, hi: f64) -> usize {
        let at = self.n;
        self.n += len;
        self.lower.extend(std::iter::repeat_n(lo, len));
        self.upper.extend(std::iter::repeat_n(hi, len));
        self.blocks.push((name, at, len));
        at
    }
}

impl Layout {
    pub fn new(config: &PlannerConfig, variant: PlannerVariant, tether: bool) -> Self {
        let aware = variant == PlannerVariant::Aware;
        let nf = config.free_intervals;
        let nc = config.contact_intervals();
        let ns = if aware { config.soft_intervals } else { nc };
        let inf = f64::INFINITY;
        let mut a = Alloc {
            n: 0,
            lower: Vec::new(),
            upper: Vec::new(),
            blocks: Vec::new(),
        };
        let vmax = config.max_pad_speed;
        let mut pad_x: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
        let mut pad_v: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
        for k in 0..2 {
            for n in 1..=nf {
                if n < nf {
                    pad_x[k].push(a.take(format!("xe{k}_{n}"), 3, -inf, inf));
                }
                pad_v[k].push(a.take(format!("ve{k}_{n}"), 3, -vmax, vmax));
            }
        }
        let state = (1..nc)
            .map(|j| a.take(format!("s_{j}"), 12, -inf, inf))
            .collect();
        let final_pose = a.take(format!("final_{nc}"), 9, -inf, inf);
        let [dl, du] = config.contact_dt_bounds;
        let phases = if aware { 2 } else { 1 };
        let dt = (0..phases)
            .map(|c| a.take(format!("dT_{c}"), 1, dl, du))
            .collect();
        let first_force = usize::from(aware);
        let mut force: [Vec<Option<usize>>; 2] = [vec![None; nc + 1], vec![None; nc + 1]];
        let mut rate: [Vec<Option<usize>>; 2] = [vec![None; nc + 1], vec![None; nc + 1]];
        for k in 0..2 {
            for j in first_force..=nc {
                // F_N ≥ 0 as a bound; tangential components free (cone below).
                let at = a.take(format!("F{k}_{j}"), 3, -inf, inf);
                if let Some(lo) = a.lower.get_mut(at) {
                    *lo = 0.0;
                }
                force[k][j] = Some(at);
                if aware {
                    rate[k][j] = Some(a.take(format!("Fd{k}_{j}"), 1, -inf, inf));
                }
            }
        }
        let mut alpha = [[None; 2]; 2];
        let mut target = [[None; 2]; 2];
        if aware {
            let [al, au] = config.alpha_bounds;
            for k in 0..2 {
                for c in 0..2 {
                    alpha[k][c] = Some(a.take(format!("alpha{k}_{c}"), 1, al, au));
                    let lo = config.min_squeeze_force;
                    target[k][c] = Some(a.take(format!("Fbar{k}_{c}"), 1, lo, inf));
                }
            }
        }
        let mut tension = vec![None; nc + 1];
        if tether {
            for (j, t) in tension.iter_mut().enumerate().skip(1) {
                *t = Some(a.take(format!("T_{j}"), 1, 0.0, inf));
            }
        }
        let mut landing_slack: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
        if aware {
            for (k, slack) in landing_slack.iter_mut().enumerate() {
                for n in 1..nf {
                    slack.push(a.take(format!("landing{k}_{n}"), 1, 0.0, inf));
                }
            }
        }
        let param_len = param::PLANES + (nf - 1) * (2 * param::PLANE_LEN + param::OBSTACLE_LEN);
        let params = a.take("params".to_owned(), param_len, 0.0, 0.0);
        Self {
            n: a.n,
            variant,
            nf,
            ns,
            nc,
            params,
            param_len,
            pad_x,
            pad_v,
            state,
            final_pose,
            dt,
            force,
            rate,
            alpha,
            target,
            tension,
            landing_slack,
            lower: a.lower,
            upper: a.upper,
            blocks: a.blocks,
        }
    }

    /// Decision variables (parameters excluded).
    pub fn decision_variables(&self) -> usize {
        self.n - self.param_len
    }

    /// Phase (0 soft / 1 stiff; 0 for the agnostic contact phase) of
    /// contact interval `j`.
    pub fn phase_of(&self, j: usize) -> usize {
        usize::from(self.dt.len() > 1 && j >= self.ns)
    }

    /// Offset of the face plane of arm `k` at approach knot `n` (`1..nf`).
    pub fn plane(&self, k: usize, n: usize) -> usize {
        self.params + param::PLANES + (k * (self.nf - 1) + (n - 1)) * param::PLANE_LEN
    }

    /// Offset of the predicted object pose at approach knot `n` (`1..nf`).
    pub fn obstacle(&self, n: usize) -> usize {
        self.params
            + param::PLANES
            + 2 * (self.nf - 1) * param::PLANE_LEN
            + (n - 1) * param::OBSTACLE_LEN
    }

    /// Offset of arm `k`'s parameter block.
    pub fn arm(&self, k: usize) -> usize {
        self.params + param::ARM + k * param::ARM_LEN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_is_contiguous_and_small() {
        let c = PlannerConfig::default();
        for (variant, tether) in [
            (PlannerVariant::Aware, true),
            (PlannerVariant::Aware, false),
            (PlannerVariant::Agnostic, false),
        ] {
            let l = Layout::new(&c, variant, tether);
            let mut next = 0;
            for (_, at, len) in &l.blocks {
                assert_eq!(*at, next);
                next += len;
            }
            assert_eq!(next, l.n);
            assert_eq!(l.lower.len(), l.n);
            assert!(l.decision_variables() < 260, "{}", l.decision_variables());
        }
    }
}
