//! The wheel–soil solver: Wong-Reece stress distribution, Janosi-Hanamoto shear, effects, and the
//! vertical balance that gives the sinkage.

use crate::bekker;
use crate::effects::{Effect, Effects, LoadSinkage};
use crate::error::ModelError;
use crate::quad::ClusteredRule;
use crate::soil::{Soil, Stress};
use crate::wheel::{OperatingPoint, Wheel};
use rayon::prelude::*;
use std::sync::OnceLock;

/// Nodes per branch (front θm..θ1 and rear θ2..θm) of the contact-arc rule.
///
/// Chosen by the convergence test `arc_quadrature_converges_to_1e_6`: with the endpoint-clustering
/// substitution 8 nodes give, against an independent tanh-sinh reference, about 1e-12 relative
/// error in load, torque and drawbar pull for n = 1 (the lunar soil), 1e-8 for n = 1.3 and 3e-7 for
/// the hardest case n = 0.6 (the stress endpoint is least smooth there); 6 nodes give 2e-6.
pub const ARC_NODES: usize = 8;
/// Nodes across the half width for the `wheel_shape` effect.
pub const WIDTH_NODES: usize = 12;

fn arc_rule() -> &'static ClusteredRule {
    static RULE: OnceLock<ClusteredRule> = OnceLock::new();
    RULE.get_or_init(|| ClusteredRule::new(ARC_NODES))
}

fn width_rule() -> &'static ClusteredRule {
    static RULE: OnceLock<ClusteredRule> = OnceLock::new();
    RULE.get_or_init(|| ClusteredRule::new(WIDTH_NODES))
}

/// Relative residual of the vertical balance at which the solve stops.
pub const LOAD_TOLERANCE: f64 = 1e-10;
/// Residual (relative, in load) below which one last secant step may be taken without
/// evaluating it. It is taken only when the step's predicted residual, from the second divided
/// difference of the last three evaluations, is below 1 % of [`LOAD_TOLERANCE`].
pub const FINAL_STEP_BELOW: f64 = 1e-7;
/// Iteration limit of the root finder (it needs 4–8 on ordinary points).
pub const MAX_ITERATIONS: u32 = 100;

/// Soil, stress distribution and effects: one wheel–soil model.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    soil: Soil,
    stress: Stress,
    effects: Effects,
}

/// The steady state of a wheel at one operating point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Sinkage of the rim's lowest point (centre plane) below the undisturbed surface, m.
    pub sinkage_m: f64,
    /// Entry angle θ1 at the centre plane, rad.
    pub entry_angle_rad: f64,
    /// Angle of maximum normal stress θm, rad.
    pub max_stress_angle_rad: f64,
    /// Exit angle θ2 (≤ 0), rad.
    pub exit_angle_rad: f64,
    /// Vertical force the soil carries at this sinkage, N (equals the load when converged).
    pub load_n: f64,
    /// Drawbar pull, N (forward positive).
    pub drawbar_n: f64,
    /// Driving torque, N·m.
    pub torque_nm: f64,
    /// Tractive efficiency DP·r(1 − s)/T; `None` when the torque is not positive.
    pub efficiency: Option<f64>,
    /// Rolling resistance T/r − DP, N.
    pub rolling_resistance_n: f64,
    /// θv = acos(1 − s): the rim point whose absolute velocity points straight down, rad.
    pub theta_v_rad: f64,
    /// Whether θv lies inside the contact arc [θ2, θ1].
    pub theta_v_in_contact: bool,
    /// Load evaluations the solve took.
    pub evaluations: u32,
}

/// The drawbar pull at one sinkage split at θv = acos(1 − s), the rim point whose absolute
/// velocity points straight down ([`Model::drawbar_split`]).
///
/// In front of θv (θv..θ1) the rim moves forward relative to the soil and bulldozes it; behind
/// it (θ2..θv) it moves backward and shears the soil into traction. Since 0 ≤ s < 1, θv lies in
/// [0, π/2) and θ2 ≤ 0, so θv is never behind the contact: when θv is not in it, it lies beyond
/// the entry angle, and the whole contact is below θv (`drawbar_above_n` is then the bulldozing
/// wedge alone, 0 without the effect). A drum integrated across its crown is split strip by
/// strip, each strip at its own θv (a smaller strip turns at the wheel's ω with a lower slip; at
/// a slip at or below zero its θv is the bottom dead centre).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrawbarSplit {
    /// The centre-plane sinkage the split is taken at (clamped into [0, r]), m.
    pub sinkage_m: f64,
    /// θv = acos(1 − s) of the wheel (centre plane), rad.
    pub theta_v_rad: f64,
    /// Entry angle θ1 = acos(1 − z/r) at the centre plane, rad (the solver's geometry).
    pub entry_angle_rad: f64,
    /// Exit angle θ2 (≤ 0) at the centre plane, rad.
    pub exit_angle_rad: f64,
    /// Whether θv lies inside the contact arc [θ2, θ1].
    pub theta_v_in_contact: bool,
    /// Drawbar pull from the contact above θv (θv..θ1) plus the bulldozing wedge ahead of the
    /// rim (`wedge_drawbar_n`), N: the bulldozing resistance (normally ≤ 0).
    pub drawbar_above_n: f64,
    /// Drawbar pull from the contact below θv (θ2..θv), N: the additional traction.
    pub drawbar_below_n: f64,
    /// The `bulldozing` effect's wedge ahead of the rim, N (≤ 0; part of `drawbar_above_n`; 0
    /// without the effect).
    pub wedge_drawbar_n: f64,
}

impl DrawbarSplit {
    /// Above plus below: the drawbar pull at this sinkage, N.
    pub fn drawbar_n(&self) -> f64 {
        self.drawbar_above_n + self.drawbar_below_n
    }

    /// The contact margin θ1 − θv, rad: negative when θv lies beyond the entry angle.
    pub fn margin_rad(&self) -> f64 {
        self.entry_angle_rad - self.theta_v_rad
    }
}

/// Outcome of a vertical-balance solve: a value the caller must look at.
#[must_use]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solve {
    /// The sinkage balances the load to [`LOAD_TOLERANCE`]: checked at the last evaluation, or,
    /// for a final unevaluated secant step from a residual below [`FINAL_STEP_BELOW`], predicted
    /// to 1 % of the tolerance from the last three evaluations. The prediction holds on the
    /// rig's range and on the hard points of the test suite; far outside it (n < 0.4, or
    /// z/r < 1e-4) the realised residual has been seen up to a few times the tolerance.
    Converged(Prediction),
    /// The iteration limit was reached; the prediction is the best bracketed estimate.
    IterationLimit(Prediction),
    /// The soil cannot carry the load: at the deepest admissible sinkage (the rim radius)
    /// it carries only `max_load_n`.
    Infeasible {
        /// Load asked for, N.
        load_n: f64,
        /// Largest load the model carries, N.
        max_load_n: f64,
        /// The sinkage bound, m.
        max_sinkage_m: f64,
    },
}

impl Solve {
    /// The prediction of a converged solve.
    pub fn converged(&self) -> Option<&Prediction> {
        match self {
            Solve::Converged(p) => Some(p),
            _ => None,
        }
    }

    /// A short status word: `converged`, `iteration_limit` or `infeasible`.
    pub fn status(&self) -> &'static str {
        match self {
            Solve::Converged(_) => "converged",
            Solve::IterationLimit(_) => "iteration_limit",
            Solve::Infeasible { .. } => "infeasible",
        }
    }
}

impl std::fmt::Display for Solve {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Solve::Converged(p) => write!(f, "converged at sinkage {:.6} m", p.sinkage_m),
            Solve::IterationLimit(p) => write!(
                f,
                "stopped at the iteration limit at sinkage {:.6} m carrying {:.6} N",
                p.sinkage_m, p.load_n
            ),
            Solve::Infeasible {
                load_n,
                max_load_n,
                max_sinkage_m,
            } => write!(
                f,
                "load {load_n} N cannot be balanced: the soil carries at most {max_load_n:.3} N at the sinkage bound {max_sinkage_m} m"
            ),
        }
    }
}

/// Outcome of a static-sinkage solve: a value the caller must look at.
#[must_use]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StaticSinkage {
    /// The sinkage at which the wheel, standing still, carries the load, m.
    Converged {
        /// Centre-plane sinkage, m.
        sinkage_m: f64,
    },
    /// The soil cannot carry the load even at a sinkage of one rim radius.
    Infeasible {
        /// Load asked for, N.
        load_n: f64,
        /// Largest load carried standing still, N.
        max_load_n: f64,
        /// The sinkage bound, m.
        max_sinkage_m: f64,
    },
}

/// Forces on the wheel at a given sinkage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Forces {
    /// Vertical force, N.
    pub load_n: f64,
    /// Drawbar pull, N.
    pub drawbar_n: f64,
    /// Driving torque, N·m.
    pub torque_nm: f64,
    /// θ1 at the centre plane, rad.
    pub entry_angle_rad: f64,
    /// θm at the centre plane, rad.
    pub max_stress_angle_rad: f64,
    /// θ2 at the centre plane, rad.
    pub exit_angle_rad: f64,
}

/// Normal and shear stress sampled along the contact arc of the centre plane.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Angle from the bottom dead centre, rad.
    pub theta_rad: Vec<f64>,
    /// Normal stress σ(θ), Pa.
    pub sigma_pa: Vec<f64>,
    /// Shear stress τ(θ), Pa.
    pub tau_pa: Vec<f64>,
}

/// One rim strip: everything about the arc integral that does not depend on the sinkage.
#[derive(Debug, Clone, Copy)]
struct Strip {
    /// Rim radius of the strip, m.
    r: f64,
    /// Shearing radius, m.
    r_s: f64,
    /// Slip of the strip.
    s: f64,
    /// Sinkage exponent.
    n: f64,
    /// The pressure–sinkage modulus at the strip's width and exponent ([`Soil::modulus`]:
    /// kc/b + kphi, or Reece's (c·k′c + γ·b·k′φ)·b⁻ⁿ), N/m^(n+2).
    k_eq: f64,
    /// Cohesive part of the shear strength, Pa (with lug thrust and speed factor).
    c_eff: f64,
    /// Frictional part of the shear strength per Pa of normal stress.
    tan_eff: f64,
    /// 1/K, 1/m.
    inv_k: f64,
    /// θm/θ1.
    frac_m: f64,
    /// θ2/θ1.
    frac_2: f64,
    /// Bulldozing resistance per unit width: `bull_lin`·z + `bull_quad`·z², N/m (0 without
    /// the effect).
    bull_lin: f64,
    bull_quad: f64,
}

/// The part of a [`Strip`] that does not depend on its radius ([`Model::strip_template`]).
#[derive(Debug, Clone, Copy)]
struct StripTemplate {
    /// Slip of the wheel.
    s_wheel: f64,
    /// The effects' shear factor (speed).
    speed: f64,
    /// Cohesion and tan φ, each times the shear factor, before the per-radius extra shear.
    c_pa: f64,
    tan_phi: f64,
    dr_s: f64,
    n: f64,
    k_eq: f64,
    inv_k: f64,
    frac_m: f64,
    frac_2: f64,
    bull_lin: f64,
    bull_quad: f64,
}

impl StripTemplate {
    /// The strip of rim radius `r` (a drum's strips are smaller than the wheel's radius).
    fn at_radius(&self, model: &Model, wheel: &Wheel, r: f64) -> Strip {
        // Strips of smaller radius turn at the wheel's ω: their own slip is lower.
        let s = 1.0 - (1.0 - self.s_wheel) * wheel.radius_m() / r;
        let (mut c_eff, mut tan_eff) = (self.c_pa, self.tan_phi);
        for e in model.effects.iter() {
            let (dc, dtan) = e.extra_shear_strength(&model.soil, wheel, r, self.speed);
            c_eff += dc;
            tan_eff += dtan;
        }
        Strip {
            r,
            r_s: r + self.dr_s,
            s,
            n: self.n,
            k_eq: self.k_eq,
            c_eff,
            tan_eff,
            inv_k: self.inv_k,
            frac_m: self.frac_m,
            frac_2: self.frac_2,
            bull_lin: self.bull_lin,
            bull_quad: self.bull_quad,
        }
    }
}

/// Per unit width forces of one strip.
#[derive(Debug, Clone, Copy, Default)]
struct StripForces {
    fz: f64,
    fx: f64,
    tq: f64,
}

#[inline(always)]
fn pow_n(x: f64, n: f64) -> f64 {
    if n == 1.0 { x } else { x.powf(n) }
}

impl Strip {
    #[inline(always)]
    fn sigma(&self, cos_eq: f64, cos1: f64) -> f64 {
        self.k_eq * pow_n((self.r * (cos_eq - cos1)).max(0.0), self.n)
    }

    #[inline(always)]
    fn tau(&self, theta: f64, sin_theta: f64, sigma: f64, theta1: f64, sin1: f64) -> f64 {
        let j = self.r_s * ((theta1 - theta) - (1.0 - self.s) * (sin1 - sin_theta));
        let strength = self.c_eff + sigma * self.tan_eff;
        (strength * (1.0 - (-j.abs() * self.inv_k).exp())).copysign(j)
    }

    fn angles(&self, z: f64) -> (f64, f64, f64) {
        let theta1 = (1.0 - (z / self.r).min(1.0)).acos();
        (theta1, self.frac_m * theta1, self.frac_2 * theta1)
    }

    /// Forces per unit width at strip sinkage `z` (> 0), with the arc rule `rule`.
    #[inline]
    fn forces(&self, z: f64, rule: &ClusteredRule) -> StripForces {
        let (theta1, theta_m, theta2) = self.angles(z);
        let (sin1, cos1) = theta1.sin_cos();
        let (hf, hr) = (theta1 - theta_m, theta_m - theta2);
        let (mut fz, mut fx, mut tq) = (0.0, 0.0, 0.0);
        for (&g, &w) in rule.frac.iter().zip(&rule.weight) {
            // Front node, clustered at θ1; the rear node maps onto the same equivalent angle.
            let tf = theta1 - hf * g;
            let (sf, cf) = tf.sin_cos();
            let sigma = self.sigma(cf, cos1);
            let tau_f = self.tau(tf, sf, sigma, theta1, sin1);
            let wf = hf * w;
            fz += wf * (self.r * sigma * cf + self.r_s * tau_f * sf);
            fx += wf * (self.r_s * tau_f * cf - self.r * sigma * sf);
            tq += wf * tau_f;
            // Rear node, clustered at θ2.
            let tr = theta2 + hr * g;
            let (sr, cr) = tr.sin_cos();
            let tau_r = self.tau(tr, sr, sigma, theta1, sin1);
            let wr = hr * w;
            fz += wr * (self.r * sigma * cr + self.r_s * tau_r * sr);
            fx += wr * (self.r_s * tau_r * cr - self.r * sigma * sr);
            tq += wr * tau_r;
        }
        // Bulldozing: horizontal, through the axle (see `Bulldozing`): drawbar pull only.
        let bulldozing = self.wedge_per_width(z);
        StripForces {
            fz,
            fx: fx - bulldozing,
            tq: tq * self.r_s * self.r_s,
        }
    }

    /// Vertical force per unit width of the strip standing still at sinkage `z`: the front-branch
    /// normal stress over the whole symmetric contact −θ1..θ1, no shear (nothing slips).
    fn static_load(&self, z: f64, rule: &ClusteredRule) -> f64 {
        let (theta1, ..) = self.angles(z);
        let cos1 = theta1.cos();
        let mut fz = 0.0;
        for (&g, &w) in rule.frac.iter().zip(&rule.weight) {
            let t = theta1 * (1.0 - g);
            let c = t.cos();
            fz += theta1 * w * self.r * self.sigma(c, cos1) * c;
        }
        2.0 * fz
    }

    /// σ and τ at angle θ for strip sinkage z.
    fn stress_at(&self, z: f64, theta: f64) -> (f64, f64) {
        let (theta1, theta_m, theta2) = self.angles(z);
        if theta > theta1 || theta < theta2 {
            return (0.0, 0.0);
        }
        self.stress_in_contact(theta, theta1, theta_m, theta2)
    }

    /// σ and τ at an angle θ of the contact [θ2, θ1] with the angles (θ1, θm, θ2): the front
    /// branch's σ in front of θm, behind it σ at the equivalent front angle (the mapping by
    /// which [`Strip::forces`] gives a rear node its front node's σ).
    #[inline]
    fn stress_in_contact(&self, theta: f64, theta1: f64, theta_m: f64, theta2: f64) -> (f64, f64) {
        let (sin1, cos1) = theta1.sin_cos();
        let cos_eq = if theta >= theta_m {
            theta.cos()
        } else {
            let u = (theta - theta2) / (theta_m - theta2);
            (theta1 - u * (theta1 - theta_m)).cos()
        };
        let sigma = self.sigma(cos_eq, cos1);
        (sigma, self.tau(theta, theta.sin(), sigma, theta1, sin1))
    }

    /// Drawbar pull per unit width from the contact of strip sinkage `z` (> 0) split at the
    /// angle `theta_split` (clamped into [θ2, θ1]): (from θs to θ1, from θ2 to θs), without the
    /// bulldozing wedge. The integrand is [`Strip::forces`]' r_s·τ·cos θ − r·σ·sin θ with the
    /// stresses of [`Strip::stress_in_contact`]; each branch (front θm..θ1, rear θ2..θm) is
    /// integrated piece by piece by `rule`, a front piece clustered at its upper end and a rear
    /// piece at its lower end, as the whole branches are in [`Strip::forces`], so a piece ending
    /// at θ1 or θ2 keeps the clustering its endpoint power law needs, and the two parts add up
    /// to [`Strip::forces`]' drawbar pull to quadrature accuracy.
    fn drawbar_split(&self, z: f64, theta_split: f64, rule: &ClusteredRule) -> (f64, f64) {
        let (theta1, theta_m, theta2) = self.angles(z);
        let ts = theta_split.clamp(theta2, theta1);
        let integrand = |theta: f64| {
            let (sigma, tau) = self.stress_in_contact(theta, theta1, theta_m, theta2);
            let (sin, cos) = theta.sin_cos();
            self.r_s * tau * cos - self.r * sigma * sin
        };
        // ∫ over [a, b] clustered at b (`at_upper`) or at a.
        let piece = |a: f64, b: f64, at_upper: bool| -> f64 {
            let h = b - a;
            if h <= 0.0 {
                return 0.0;
            }
            rule.frac
                .iter()
                .zip(&rule.weight)
                .map(|(&g, &w)| {
                    let theta = if at_upper { b - h * g } else { a + h * g };
                    h * w * integrand(theta)
                })
                .sum()
        };
        if ts >= theta_m {
            (
                piece(ts, theta1, true),
                piece(theta_m, ts, true) + piece(theta2, theta_m, false),
            )
        } else {
            (
                piece(theta_m, theta1, true) + piece(ts, theta_m, false),
                piece(theta2, ts, false),
            )
        }
    }

    /// The bulldozing wedge's resistance per unit width at strip sinkage `z`, N/m (0 without
    /// the effect): subtracted from the drawbar pull in [`Strip::forces`].
    fn wedge_per_width(&self, z: f64) -> f64 {
        (self.bull_lin + self.bull_quad * z) * z
    }
}

/// The number of constants of a [`Strip`] that a model parameter can move without moving the
/// strip itself ([`Strip::constants`]).
pub(crate) const STRIP_CONSTANTS: usize = 11;
/// A direction of [`Strip::forces_and_tangents`]: the change of each constant, then of the
/// strip's sinkage.
const DIRECTION_LEN: usize = STRIP_CONSTANTS + 1;

impl Strip {
    /// The constants a parameter can move with the strip's place (radius, sinkage, width) held:
    /// r_s, s, n, k_eq, c_eff, tan_eff, 1/K, θm/θ1, θ2/θ1 and the two bulldozing terms, in
    /// the order [`Strip::forces_and_tangents`] reads a direction in.
    fn constants(&self) -> [f64; STRIP_CONSTANTS] {
        [
            self.r_s,
            self.s,
            self.n,
            self.k_eq,
            self.c_eff,
            self.tan_eff,
            self.inv_k,
            self.frac_m,
            self.frac_2,
            self.bull_lin,
            self.bull_quad,
        ]
    }

    /// For each direction `dirs[k]` (a change of [`Strip::constants`] per unit of some
    /// parameter, then of the strip's sinkage), the derivative of [`Strip::forces`] at sinkage
    /// `z` (> 0) along it, written to `out[k]`: forward-mode differentiation of the same
    /// quadrature, so each node's sin, cos, power and exponential are computed once for every
    /// direction. The nodes move with θ1 (through the sinkage), θm/θ1 and θ2/θ1
    /// (the branches are integrated over [θm, θ1] and [θ2, θm]), which the derivative follows
    /// through the node angles and weights.
    fn forces_and_tangents(
        &self,
        z: f64,
        rule: &ClusteredRule,
        dirs: &[[f64; DIRECTION_LEN]],
        out: &mut [StripForces],
    ) {
        let (theta1, theta_m, theta2) = self.angles(z);
        let (sin1, cos1) = theta1.sin_cos();
        let (hf, hr) = (theta1 - theta_m, theta_m - theta2);
        // The torque's sum before the r_s² factor (its derivative in r_s needs it).
        let mut tq = 0.0;
        for d in out.iter_mut() {
            *d = StripForces::default();
        }
        // θ1 = acos(1 − z/r): dθ1/dz = 1/(r·sin θ1); at z = r (the sinkage is never taken
        // beyond) the slope from below, 1/r.
        let theta1_per_z = if sin1 > 0.0 {
            1.0 / (self.r * sin1)
        } else {
            0.0
        };
        // τ and its derivative along one direction at angle θ (moving by dθ, θ1 by dθ1) with
        // σ (moving by dσ): τ = sgn(j)·S·(1 − e^(−|j|/K)), S = c + σ·tanφ.
        let tau_d = |theta: f64,
                     sin_t: f64,
                     cos_t: f64,
                     sigma: f64,
                     d: &[f64; DIRECTION_LEN],
                     d_theta1: f64,
                     d_theta: f64,
                     d_sigma: f64| {
            let jb = (theta1 - theta) - (1.0 - self.s) * (sin1 - sin_t);
            let j = self.r_s * jb;
            let strength = self.c_eff + sigma * self.tan_eff;
            let e = (-j.abs() * self.inv_k).exp();
            let d_jb = d_theta1 - d_theta + d[1] * (sin1 - sin_t)
                - (1.0 - self.s) * (cos1 * d_theta1 - cos_t * d_theta);
            let d_j = d[0] * jb + self.r_s * d_jb;
            let d_strength = d[4] + d_sigma * self.tan_eff + sigma * d[5];
            (1.0 - e).copysign(j) * d_strength + strength * e * (d_j * self.inv_k + j * d[6])
        };
        for (&g, &w) in rule.frac.iter().zip(&rule.weight) {
            let tf = theta1 - hf * g;
            let (sf, cf) = tf.sin_cos();
            let x = self.r * (cf - cos1);
            let sigma = self.sigma(cf, cos1);
            let tau_f = self.tau(tf, sf, sigma, theta1, sin1);
            let wf = hf * w;
            let tr = theta2 + hr * g;
            let (sr, cr) = tr.sin_cos();
            let tau_r = self.tau(tr, sr, sigma, theta1, sin1);
            let wr = hr * w;
            let front_z = self.r * sigma * cf + self.r_s * tau_f * sf;
            let front_x = self.r_s * tau_f * cf - self.r * sigma * sf;
            let rear_z = self.r * sigma * cr + self.r_s * tau_r * sr;
            let rear_x = self.r_s * tau_r * cr - self.r * sigma * sr;
            tq += wf * tau_f + wr * tau_r;
            // σ = k·x^n, x = r(cos θ − cos θ1): ∂σ/∂k = x^n, ∂σ/∂n = σ·ln x, ∂σ/∂x = σ·n/x.
            let (ln_x, sigma_per_x, x_n) = if x > 0.0 {
                (x.ln(), sigma * self.n / x, pow_n(x, self.n))
            } else {
                (0.0, 0.0, 0.0)
            };
            for (d, o) in dirs.iter().zip(out.iter_mut()) {
                let d_theta1 = theta1_per_z * d[STRIP_CONSTANTS];
                // hf = θ1(1 − fm), hr = θ1(fm − f2); tf = θ1 − hf·g, tr = f2·θ1 + hr·g.
                let d_hf = (1.0 - self.frac_m) * d_theta1 - theta1 * d[7];
                let d_hr = (self.frac_m - self.frac_2) * d_theta1 + theta1 * (d[7] - d[8]);
                let d_tf = d_theta1 - g * d_hf;
                let d_tr = self.frac_2 * d_theta1 + theta1 * d[8] + g * d_hr;
                let d_x = self.r * (sin1 * d_theta1 - sf * d_tf);
                let d_sigma = d[3] * x_n + sigma * ln_x * d[2] + sigma_per_x * d_x;
                let d_tau_f = tau_d(tf, sf, cf, sigma, d, d_theta1, d_tf, d_sigma);
                let d_tau_r = tau_d(tr, sr, cr, sigma, d, d_theta1, d_tr, d_sigma);
                let d_front_z = self.r * (d_sigma * cf - sigma * sf * d_tf)
                    + d[0] * tau_f * sf
                    + self.r_s * (d_tau_f * sf + tau_f * cf * d_tf);
                let d_front_x = d[0] * tau_f * cf + self.r_s * (d_tau_f * cf - tau_f * sf * d_tf)
                    - self.r * (d_sigma * sf + sigma * cf * d_tf);
                let d_rear_z = self.r * (d_sigma * cr - sigma * sr * d_tr)
                    + d[0] * tau_r * sr
                    + self.r_s * (d_tau_r * sr + tau_r * cr * d_tr);
                let d_rear_x = d[0] * tau_r * cr + self.r_s * (d_tau_r * cr - tau_r * sr * d_tr)
                    - self.r * (d_sigma * sr + sigma * cr * d_tr);
                o.fz += w * (d_hf * front_z + d_hr * rear_z) + wf * d_front_z + wr * d_rear_z;
                o.fx += w * (d_hf * front_x + d_hr * rear_x) + wf * d_front_x + wr * d_rear_x;
                o.tq += w * (d_hf * tau_f + d_hr * tau_r) + wf * d_tau_f + wr * d_tau_r;
            }
        }
        for (d, o) in dirs.iter().zip(out.iter_mut()) {
            // The wedge (bl + bq·z)·z.
            o.fx -= (d[9] + d[10] * z) * z
                + (self.bull_lin + 2.0 * self.bull_quad * z) * d[STRIP_CONSTANTS];
            o.tq = o.tq * self.r_s * self.r_s + tq * 2.0 * self.r_s * d[0];
        }
    }
}

/// A strip in place: the strip, its own sinkage and the width it stands for.
#[derive(Debug, Clone, Copy)]
struct PlacedStrip {
    strip: Strip,
    z: f64,
    width: f64,
}

/// The strips in contact at one centre-plane sinkage, as [`Model::forces`] integrates them
/// (see [`Model::strips_at`]). For [`crate::sensitivity`]: the derivatives of the forces with
/// respect to a parameter that moves only the strips' constants, not their places, come from
/// one [`StripSet::tangents`] pass instead of two force evaluations per parameter.
#[derive(Debug, Clone)]
pub(crate) struct StripSet {
    strips: Vec<PlacedStrip>,
    /// Integrated across a crown (`wheel_shape` on a drum).
    crowned: bool,
}

impl StripSet {
    /// Every strip's [`Strip::constants`], one after another.
    pub(crate) fn constants(&self) -> Vec<f64> {
        self.strips
            .iter()
            .flat_map(|p| p.strip.constants())
            .collect()
    }

    /// [`StripSet::constants`] of `other` when it places the same strips as `self` (the same
    /// number, each of the same radius, sinkage and width, bit for bit), else `None`: the
    /// parameter that made `other` moves the strips (the crown of `wheel_shape`), and its
    /// derivative needs whole force evaluations.
    pub(crate) fn constants_if_placed_alike(&self, other: &StripSet) -> Option<Vec<f64>> {
        let alike = self.strips.len() == other.strips.len()
            && self.strips.iter().zip(&other.strips).all(|(a, b)| {
                a.strip.r.to_bits() == b.strip.r.to_bits()
                    && a.z.to_bits() == b.z.to_bits()
                    && a.width.to_bits() == b.width.to_bits()
            });
        alike.then(|| other.constants())
    }

    /// Whether the strips stay in place when the centre-plane sinkage changes (only their
    /// own sinkages change with it, one for one): true unless the wheel is integrated across a
    /// crown, whose reach, strip radii and widths move with the sinkage.
    pub(crate) fn follows_sinkage(&self) -> bool {
        !self.crowned
    }

    /// The derivatives of (load N, drawbar pull N, torque N·m) of the set, as
    /// [`Model::forces`] sums them, along each direction of `dirs`: a change of
    /// [`StripSet::constants`] (laid out alike) and of the centre-plane sinkage, m (which must
    /// be 0 unless [`StripSet::follows_sinkage`]).
    pub(crate) fn tangents(&self, dirs: &[(Vec<f64>, f64)]) -> Vec<[f64; 3]> {
        let rule = arc_rule();
        let mut d_total = vec![[0.0; 3]; dirs.len()];
        let mut strip_dirs = vec![[0.0; DIRECTION_LEN]; dirs.len()];
        let mut out = vec![StripForces::default(); dirs.len()];
        for (i, p) in self.strips.iter().enumerate() {
            let at = i * STRIP_CONSTANTS;
            for (sd, (d, dz)) in strip_dirs.iter_mut().zip(dirs) {
                sd[..STRIP_CONSTANTS].copy_from_slice(&d[at..at + STRIP_CONSTANTS]);
                sd[STRIP_CONSTANTS] = *dz;
            }
            p.strip
                .forces_and_tangents(p.z, rule, &strip_dirs, &mut out);
            for (t, o) in d_total.iter_mut().zip(&out) {
                t[0] += o.fz * p.width;
                t[1] += o.fx * p.width;
                t[2] += o.tq * p.width;
            }
        }
        d_total
    }
}

impl Model {
    /// A model from validated soil and stress parameters and a set of effects.
    ///
    /// Each effect checks itself against the soil
    /// ([`EffectLaw::check_soil`](crate::effects::EffectLaw::check_soil)): a `slip_sinkage`
    /// coefficient that would take the exponent past [`Soil::N_MAX`] at some slip is refused.
    pub fn new(soil: Soil, stress: Stress, effects: Effects) -> Result<Self, ModelError> {
        for e in effects.iter() {
            e.check_soil(&soil)?;
        }
        Ok(Model {
            soil,
            stress,
            effects,
        })
    }

    /// This model under gravity `to_m_s2`, its soil measured under `measured_m_s2`
    /// ([`Soil::at_gravity`]). A Reece soil takes γ = ρ·g at the new gravity, and bulldozing
    /// reads that γ; a Bekker soil keeps kc and scales kphi, and bulldozing's own unit weight
    /// is scaled likewise, by `to_m_s2 / measured_m_s2`. `load_sinkage`'s reference load is
    /// scaled by the same ratio: the exponent follows the contact pressure, and under a weaker
    /// gravity the same pressure comes with a proportionally smaller load. The stress
    /// distribution and the other effects are dimensionless and kept.
    pub fn at_gravity(&self, to_m_s2: f64, measured_m_s2: f64) -> Result<Model, ModelError> {
        let soil = self.soil.at_gravity(to_m_s2, measured_m_s2)?;
        let ratio = to_m_s2 / measured_m_s2;
        let effects = Effects::new(
            self.effects
                .iter()
                .map(|e| match e {
                    Effect::Bulldozing(b) if !soil.is_reece() => b
                        .at_unit_weight(b.unit_weight_n_m3() * ratio)
                        .map(Effect::Bulldozing),
                    Effect::LoadSinkage(l) => {
                        LoadSinkage::new(l.beta(), l.w_ref_n() * ratio).map(Effect::LoadSinkage)
                    }
                    other => Ok(other),
                })
                .collect::<Result<Vec<_>, _>>()?,
        )?;
        Model::new(soil, self.stress, effects)
    }

    /// The classical model: no effects.
    pub fn classical(soil: Soil, stress: Stress) -> Self {
        Model {
            soil,
            stress,
            effects: Effects::none(),
        }
    }

    /// Soil parameters.
    pub fn soil(&self) -> &Soil {
        &self.soil
    }
    /// Stress-distribution parameters.
    pub fn stress(&self) -> &Stress {
        &self.stress
    }
    /// The effects.
    pub fn effects(&self) -> &Effects {
        &self.effects
    }
    /// The effects as a list, in id order.
    pub fn effect_list(&self) -> Vec<Effect> {
        self.effects.list()
    }

    /// The same soil and stress with other effects.
    pub fn with_effects(&self, effects: Effects) -> Result<Self, ModelError> {
        Model::new(self.soil, self.stress, effects)
    }

    /// Sinkage exponent at slip s (with `slip_sinkage`: n0 + n1·s), without the load term of
    /// `load_sinkage` (see [`Model::sinkage_exponent_at`]): the soil's n through each effect's
    /// [`EffectLaw::exponent_at_slip`](crate::effects::EffectLaw::exponent_at_slip).
    pub fn sinkage_exponent(&self, slip: f64) -> f64 {
        self.effects
            .iter()
            .fold(self.soil.n(), |n, e| e.exponent_at_slip(n, slip))
    }

    /// Sinkage exponent at an operating point: [`Model::sinkage_exponent`] at its slip, plus
    /// with `load_sinkage` β·ln(W/W_ref) at its load, clipped to
    /// [[`LoadSinkage::N_EFF_MIN`](crate::LoadSinkage::N_EFF_MIN), 2.5].
    pub fn sinkage_exponent_at(&self, point: &OperatingPoint) -> f64 {
        self.exponent(point.slip(), point.load_n())
    }

    /// [`Model::sinkage_exponent`] through each effect's
    /// [`EffectLaw::exponent_at_load`](crate::effects::EffectLaw::exponent_at_load).
    fn exponent(&self, slip: f64, load_n: f64) -> f64 {
        self.effects
            .iter()
            .fold(self.sinkage_exponent(slip), |n, e| {
                e.exponent_at_load(n, load_n)
            })
    }

    fn strip(&self, wheel: &Wheel, point: &OperatingPoint, r: f64) -> Strip {
        self.strip_of_width(wheel, point, r, wheel.width_m())
    }

    /// The width Bekker's kc/b uses on a drum integrated across its crown: the width actually in
    /// contact, 2·reach (the part of the crown below the soil surface), not the full width b; at
    /// least [`Model::MIN_CONTACT_WIDTH_FRACTION`] of b (Bekker's law is a plate law fitted to
    /// plates of a few centimetres: a contact narrower than that is taken at that width).
    fn contact_width(wheel: &Wheel, reach: f64) -> f64 {
        (2.0 * reach).clamp(
            Self::MIN_CONTACT_WIDTH_FRACTION * wheel.width_m(),
            wheel.width_m(),
        )
    }

    /// Smallest contact width of a drum's pressure-sinkage term, as a fraction of its width.
    pub const MIN_CONTACT_WIDTH_FRACTION: f64 = 0.1;

    /// [`Model::strip`] with the pressure-sinkage term kc/b taken at width `b_m`.
    fn strip_of_width(&self, wheel: &Wheel, point: &OperatingPoint, r: f64, b_m: f64) -> Strip {
        self.strip_template(wheel, point, b_m)
            .at_radius(self, wheel, r)
    }

    /// What the strips of one force evaluation share (all but their radius): built once per
    /// evaluation, not once per strip of a crown.
    fn strip_template(&self, wheel: &Wheel, point: &OperatingPoint, b_m: f64) -> StripTemplate {
        let soil = &self.soil;
        // The effects through their hooks (see `EffectLaw`), in registry order: the shear
        // factors multiply; the shearing-radius increases, the extra shear strengths (already
        // scaled by the shear factor, added per strip in [`StripTemplate::at_radius`]) and the
        // horizontal resistances add.
        let speed = self
            .effects
            .iter()
            .fold(1.0, |f, e| f * e.shear_factor(point.speed_m_s()));
        let mut dr_s = 0.0;
        let (mut bull_lin, mut bull_quad) = (0.0, 0.0);
        for e in self.effects.iter() {
            dr_s += e.shearing_radius_increase_m(wheel);
            let (lin, quad) = e.resistance_per_width(soil);
            bull_lin += lin;
            bull_quad += quad;
        }
        let n = self.sinkage_exponent_at(point);
        let s_wheel = point.slip();
        StripTemplate {
            s_wheel,
            speed,
            c_pa: soil.cohesion_pa() * speed,
            tan_phi: soil.tan_phi() * speed,
            dr_s,
            n,
            k_eq: soil.modulus(b_m, n),
            inv_k: 1.0 / soil.shear_modulus_m(),
            frac_m: self.stress.max_stress_fraction(s_wheel),
            frac_2: self.stress.exit_fraction(s_wheel),
            bull_lin,
            bull_quad,
        }
    }

    /// Whether the rim is integrated across the width (a drum wheel with `wheel_shape`): the
    /// crown exponent of the first effect with a
    /// [`EffectLaw::crown_profile`](crate::effects::EffectLaw::crown_profile).
    fn crown_exponent(&self, wheel: &Wheel) -> Option<crate::effects::CrownProfile> {
        self.effects.iter().find_map(|e| e.crown_profile(wheel))
    }

    /// Forces at a given centre-plane sinkage `sinkage_m` (≥ 0; clamped to the rim radius).
    pub fn forces(&self, wheel: &Wheel, point: &OperatingPoint, sinkage_m: f64) -> Forces {
        self.forces_with_rule(wheel, point, sinkage_m, arc_rule())
    }

    /// [`Model::forces`] with another arc rule (for the quadrature convergence test).
    pub(crate) fn forces_with_rule(
        &self,
        wheel: &Wheel,
        point: &OperatingPoint,
        sinkage_m: f64,
        arc: &ClusteredRule,
    ) -> Forces {
        let z = sinkage_m.clamp(0.0, wheel.radius_m());
        let big_r = wheel.radius_m();
        let centre = self.strip(wheel, point, big_r);
        if z <= 0.0 {
            return Forces {
                load_n: 0.0,
                drawbar_n: 0.0,
                torque_nm: 0.0,
                entry_angle_rad: 0.0,
                max_stress_angle_rad: 0.0,
                exit_angle_rad: 0.0,
            };
        }
        let (mut fz, mut fx, mut tq) = (0.0, 0.0, 0.0);
        self.for_each_strip(wheel, point, &centre, z, |strip, zy, dy| {
            let f = strip.forces(zy, arc);
            fz += f.fz * dy;
            fx += f.fx * dy;
            tq += f.tq * dy;
        });
        let (theta1, theta_m, theta2) = centre.angles(z);
        Forces {
            load_n: fz,
            drawbar_n: fx,
            torque_nm: tq,
            entry_angle_rad: theta1,
            max_stress_angle_rad: theta_m,
            exit_angle_rad: theta2,
        }
    }

    /// The strips [`Model::forces`] integrates at centre-plane sinkage `sinkage_m` (clamped to
    /// the rim radius; none at 0), each with its own sinkage and width.
    pub(crate) fn strips_at(
        &self,
        wheel: &Wheel,
        point: &OperatingPoint,
        sinkage_m: f64,
    ) -> StripSet {
        let z = sinkage_m.clamp(0.0, wheel.radius_m());
        let mut strips = Vec::new();
        if z > 0.0 {
            let centre = self.strip(wheel, point, wheel.radius_m());
            self.for_each_strip(wheel, point, &centre, z, |strip, zy, dy| {
                strips.push(PlacedStrip {
                    strip: *strip,
                    z: zy,
                    width: dy,
                })
            });
        }
        StripSet {
            strips,
            crowned: self.crown_exponent(wheel).is_some(),
        }
    }

    /// Each rim strip in contact at centre-plane sinkage `z` (> 0, at most the radius), with
    /// its own sinkage and the width it stands for: a cylinder (or a drum without
    /// `wheel_shape`) is the one strip `centre` (the centre plane's) of the full width at `z`; a drum with `wheel_shape` is
    /// integrated across its crown (see [`Model::forces`]), both halves at once.
    fn for_each_strip(
        &self,
        wheel: &Wheel,
        point: &OperatingPoint,
        centre: &Strip,
        z: f64,
        mut f: impl FnMut(&Strip, f64, f64),
    ) {
        let big_r = wheel.radius_m();
        match self.crown_exponent(wheel) {
            None => f(centre, z, wheel.width_m()),
            Some(crown) => {
                let p = crown.exponent;
                let half = 0.5 * wheel.width_m();
                let drop = crown.depth * (big_r - wheel.edge_radius_m());
                // Strips touch the soil out to where the crown has risen by the sinkage.
                let reach = (half * (z / drop).powf(1.0 / p)).min(half);
                let b_c = Self::contact_width(wheel, reach);
                let template = self.strip_template(wheel, point, b_c);
                let rule = width_rule();
                for (&g, &w) in rule.frac.iter().zip(&rule.weight) {
                    let y = reach * (1.0 - g);
                    let r = big_r - drop * (y / half).powf(p);
                    let zy = z - (big_r - r);
                    if zy <= 0.0 {
                        continue;
                    }
                    // Both halves.
                    f(&template.at_radius(self, wheel, r), zy, 2.0 * reach * w);
                }
            }
        }
    }

    /// The drawbar pull at centre-plane sinkage `sinkage_m` split at θv: the part from the
    /// contact above θv (θv..θ1, where the rim moves forward relative to the soil and bulldozes
    /// it) and the part below it (θ2..θv, where it moves backward and adds traction). The same
    /// stresses and arc rule as [`Model::forces`] (see [`DrawbarSplit`]); the two parts add up
    /// to its drawbar pull to quadrature accuracy. Give a solved point's
    /// [`Prediction::sinkage_m`] for a model curve, a run's measured sinkage for the split at
    /// the run's geometry.
    pub fn drawbar_split(
        &self,
        wheel: &Wheel,
        point: &OperatingPoint,
        sinkage_m: f64,
    ) -> DrawbarSplit {
        let z = sinkage_m.clamp(0.0, wheel.radius_m());
        let theta_v = bekker::theta_v_rad(point.slip());
        let centre = self.strip(wheel, point, wheel.radius_m());
        let (theta1, _, theta2) = if z > 0.0 {
            centre.angles(z)
        } else {
            (0.0, 0.0, 0.0)
        };
        let (mut above, mut below, mut wedge) = (0.0, 0.0, 0.0);
        if z > 0.0 {
            self.for_each_strip(wheel, point, &centre, z, |strip, zy, dy| {
                // A strip's own θv: a drum's smaller strips turn at the wheel's ω, so their
                // slip is lower. Below zero no rim point moves straight down: every point moves
                // forward relative to the soil and the whole strip is above (split at θ2).
                let split = if strip.s < 0.0 {
                    f64::NEG_INFINITY
                } else {
                    bekker::theta_v_rad(strip.s)
                };
                let (a, b) = strip.drawbar_split(zy, split, arc_rule());
                let w = strip.wedge_per_width(zy);
                above += (a - w) * dy;
                below += b * dy;
                wedge -= w * dy;
            });
        }
        DrawbarSplit {
            sinkage_m: z,
            theta_v_rad: theta_v,
            entry_angle_rad: theta1,
            exit_angle_rad: theta2,
            theta_v_in_contact: theta_v <= theta1 && theta_v >= theta2,
            drawbar_above_n: above,
            drawbar_below_n: below,
            wedge_drawbar_n: wedge,
        }
    }

    /// Solve for the sinkage that balances the vertical load.
    ///
    /// A safeguarded secant iteration on g(u) = ln W(e^u) − ln W_target with u = ln z: the first
    /// guess is Bekker's static sinkage, a bracket inside (0, r] is kept throughout, and bisection
    /// takes over whenever a secant step leaves the bracket or the bracket stops halving, so the
    /// iteration converges for any continuous W(z) with a sign change in the bracket.
    pub fn solve(&self, wheel: &Wheel, point: &OperatingPoint) -> Solve {
        self.solve_from(wheel, point, f64::NAN)
    }

    /// [`Model::solve`] warm-started from `guess_sinkage_m` (e.g. the sinkage of the same point
    /// at the previous step of a fit) instead of Bekker's static sinkage. The same iteration
    /// with the same safeguards: a guess that is not finite or not positive falls back to the
    /// Bekker guess, one outside (0, r] is clamped into it.
    pub fn solve_from(&self, wheel: &Wheel, point: &OperatingPoint, guess_sinkage_m: f64) -> Solve {
        let target = point.load_n();
        let ln_target = target.ln();
        let z_max = wheel.radius_m();
        let n = self.sinkage_exponent_at(point);
        let mut evaluations = 0u32;
        let mut eval = |u: f64| {
            evaluations += 1;
            let f = self.forces(wheel, point, u.exp());
            let g = if f.load_n > 0.0 {
                f.load_n.ln() - ln_target
            } else {
                f64::NEG_INFINITY
            };
            (g, f)
        };
        let guess = if guess_sinkage_m.is_finite() && guess_sinkage_m > 0.0 {
            guess_sinkage_m
        } else {
            // kc + b·kphi = b·modulus: the closed form in either soil form.
            bekker::static_sinkage_m(
                0.0,
                self.soil.modulus(wheel.width_m(), n),
                n,
                wheel.width_m(),
                2.0 * z_max,
                target,
            )
        }
        .clamp(1e-9 * z_max, z_max);
        let u_max = z_max.ln();
        let slope0 = n + 0.5; // W ∝ z^(n+1/2) at small sinkage
        // Bracket in u: g(lo) < 0 and, once `hi_known`, g(hi) > 0.
        let (mut lo, mut hi, mut hi_known) = ((1e-12 * z_max).ln(), u_max, false);
        let (mut u, (mut g, mut f)) = (guess.ln(), eval(guess.ln()));
        let mut prev: Option<(f64, f64, Forces)> = None;
        // The previous secant slope and the older of its two points, for the second divided
        // difference g[u_older, u_prev, u] that predicts a secant step's residual.
        let mut prev_slope: Option<(f64, f64)> = None;
        let mut width_at_check = f64::INFINITY;
        for iteration in 0..MAX_ITERATIONS {
            if g.abs() <= LOAD_TOLERANCE {
                return Solve::Converged(self.prediction(wheel, point, u.exp(), f, evaluations));
            }
            if g < 0.0 {
                lo = u;
            } else {
                hi = u;
                hi_known = true;
            }
            let secant = match prev {
                Some((up, gp, fp)) if g.is_finite() && gp.is_finite() && up != u => {
                    Some(((g - gp) / (u - up), up, fp)).filter(|(m, ..)| *m > 0.0)
                }
                _ => None,
            };
            let slope = secant.map_or(slope0, |(m, ..)| m);
            let mut next = if g.is_finite() {
                u - g / slope
            } else {
                u + 1.0
            };
            if !hi_known && next >= u_max {
                // About to step past the sinkage bound: look at the bound itself.
                let (g_max, f_max) = eval(u_max);
                if g_max < 0.0 {
                    return Solve::Infeasible {
                        load_n: target,
                        max_load_n: f_max.load_n,
                        max_sinkage_m: z_max,
                    };
                }
                hi_known = true;
            }
            // Every third step the bracket must have halved, or we bisect.
            let stalled = hi_known && iteration % 3 == 2 && {
                let w = hi - lo;
                let s = w > 0.5 * width_at_check;
                width_at_check = w;
                s
            };
            if stalled || next <= lo || next >= hi {
                next = 0.5 * (lo + hi);
            } else if let Some((_, up, fp)) = secant.filter(|&(m, up, _)| {
                // The residual at the secant step is g[up, u, next]·(next − u)·(next − up)
                // exactly (Newton's interpolation remainder); g[up, u, next] is estimated by
                // the divided difference of the last three points.
                let curvature = match prev_slope {
                    Some((m_old, u_old)) if u != u_old => (m - m_old) / (u - u_old),
                    _ => return false,
                };
                g.abs() <= FINAL_STEP_BELOW
                    && (curvature * (next - u) * (next - up)).abs() <= 0.01 * LOAD_TOLERANCE
            }) {
                // The last secant step, taken without another evaluation (predicted residual
                // below 1 % of LOAD_TOLERANCE). The forces at the new sinkage are extrapolated
                // linearly in u from the last two evaluations, with an error of the same second
                // order.
                let t = (next - u) / (u - up);
                let lerp = |a: f64, b: f64| b + (b - a) * t;
                let fe = Forces {
                    load_n: lerp(fp.load_n, f.load_n),
                    drawbar_n: lerp(fp.drawbar_n, f.drawbar_n),
                    torque_nm: lerp(fp.torque_nm, f.torque_nm),
                    entry_angle_rad: lerp(fp.entry_angle_rad, f.entry_angle_rad),
                    max_stress_angle_rad: lerp(fp.max_stress_angle_rad, f.max_stress_angle_rad),
                    exit_angle_rad: lerp(fp.exit_angle_rad, f.exit_angle_rad),
                };
                return Solve::Converged(self.prediction(
                    wheel,
                    point,
                    next.exp(),
                    fe,
                    evaluations,
                ));
            }
            if hi - lo <= 4.0 * f64::EPSILON * hi.abs().max(1.0) {
                break;
            }
            prev_slope = secant.map(|(m, up, _)| (m, up));
            prev = Some((u, g, f));
            u = next;
            (g, f) = eval(u);
        }
        let p = self.prediction(wheel, point, u.exp(), f, evaluations);
        if g.abs() <= LOAD_TOLERANCE {
            Solve::Converged(p)
        } else {
            Solve::IterationLimit(p)
        }
    }

    fn prediction(
        &self,
        wheel: &Wheel,
        point: &OperatingPoint,
        sinkage_m: f64,
        f: Forces,
        evaluations: u32,
    ) -> Prediction {
        let r = wheel.radius_m();
        let s = point.slip();
        let theta_v = bekker::theta_v_rad(s);
        Prediction {
            sinkage_m,
            entry_angle_rad: f.entry_angle_rad,
            max_stress_angle_rad: f.max_stress_angle_rad,
            exit_angle_rad: f.exit_angle_rad,
            load_n: f.load_n,
            drawbar_n: f.drawbar_n,
            torque_nm: f.torque_nm,
            efficiency: tractive_efficiency(f.drawbar_n, f.torque_nm, r, s),
            rolling_resistance_n: rolling_resistance_n(f.torque_nm, r, f.drawbar_n),
            theta_v_rad: theta_v,
            theta_v_in_contact: theta_v <= f.entry_angle_rad && theta_v >= f.exit_angle_rad,
            evaluations,
        }
    }

    /// Vertical load the wheel carries standing still at centre-plane sinkage `sinkage_m`, N:
    /// the normal stress of the front branch, σ = (kc/b + kphi)·(r(cos θ − cos θ1))^n with the
    /// sinkage exponent at zero slip, over the whole symmetric contact −θ1..θ1, and no shear.
    /// A drum with `wheel_shape` is integrated strip by strip over its crown, as in [`Model::forces`].
    /// With `load_sinkage` the exponent is taken at its reference load (no load term); see
    /// [`Model::static_sinkage`] for the exponent at the wheel's own load.
    pub fn static_load_n(&self, wheel: &Wheel, sinkage_m: f64) -> f64 {
        let load_n = self
            .effects
            .iter()
            .find_map(|e| e.reference_load_n())
            .unwrap_or(1.0);
        self.static_load_at(wheel, sinkage_m, load_n)
    }

    /// [`Model::static_load_n`] with the sinkage exponent at the load `load_n`.
    fn static_load_at(&self, wheel: &Wheel, sinkage_m: f64, load_n: f64) -> f64 {
        let z = sinkage_m.clamp(0.0, wheel.radius_m());
        if z <= 0.0 {
            return 0.0;
        }
        let still = OperatingPoint::still(load_n);
        let big_r = wheel.radius_m();
        match self.crown_exponent(wheel) {
            None => self.strip(wheel, &still, big_r).static_load(z, arc_rule()) * wheel.width_m(),
            Some(crown) => {
                let p = crown.exponent;
                let half = 0.5 * wheel.width_m();
                let drop = crown.depth * (big_r - wheel.edge_radius_m());
                let reach = (half * (z / drop).powf(1.0 / p)).min(half);
                let b_c = Self::contact_width(wheel, reach);
                let template = self.strip_template(wheel, &still, b_c);
                let rule = width_rule();
                let mut fz = 0.0;
                for (&g, &w) in rule.frac.iter().zip(&rule.weight) {
                    let y = reach * (1.0 - g);
                    let r = big_r - drop * (y / half).powf(p);
                    let zy = z - (big_r - r);
                    if zy > 0.0 {
                        let strip = template.at_radius(self, wheel, r);
                        fz += strip.static_load(zy, arc_rule()) * 2.0 * reach * w;
                    }
                }
                fz
            }
        }
    }

    /// Sinkage of the wheel standing still under `point`'s load (the pre-roll of a run, before
    /// the carriage moves): the sinkage at which [`Model::static_load_n`] carries the load
    /// (with `load_sinkage`, the exponent at this load). The point's slip and speed play no part. The static load rises with the sinkage, so a
    /// bisection in ln z converges to 1e-12 of the sinkage whenever the load can be carried.
    pub fn static_sinkage(&self, wheel: &Wheel, point: &OperatingPoint) -> StaticSinkage {
        let target = point.load_n();
        let z_max = wheel.radius_m();
        let max_load_n = self.static_load_at(wheel, z_max, target);
        if max_load_n < target {
            return StaticSinkage::Infeasible {
                load_n: target,
                max_load_n,
                max_sinkage_m: z_max,
            };
        }
        let (mut lo, mut hi) = ((1e-12 * z_max).ln(), z_max.ln());
        while hi - lo > 1e-12 {
            let mid = 0.5 * (lo + hi);
            if self.static_load_at(wheel, mid.exp(), target) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        StaticSinkage::Converged {
            sinkage_m: (0.5 * (lo + hi)).exp(),
        }
    }

    /// σ(θ) and τ(θ) at `samples` evenly spaced angles over [θ2, θ1] of the centre plane.
    pub fn profile(
        &self,
        wheel: &Wheel,
        point: &OperatingPoint,
        sinkage_m: f64,
        samples: usize,
    ) -> Profile {
        let strip = self.strip(wheel, point, wheel.radius_m());
        let z = sinkage_m.clamp(0.0, wheel.radius_m());
        let (theta1, _, theta2) = strip.angles(z);
        let m = samples.max(2);
        let mut out = Profile {
            theta_rad: Vec::with_capacity(m),
            sigma_pa: Vec::with_capacity(m),
            tau_pa: Vec::with_capacity(m),
        };
        for i in 0..m {
            let theta = theta2 + (theta1 - theta2) * i as f64 / (m - 1) as f64;
            let (sigma, tau) = strip.stress_at(z, theta);
            out.theta_rad.push(theta);
            out.sigma_pa.push(sigma);
            out.tau_pa.push(tau);
        }
        out
    }
}

/// Tractive efficiency DP·r(1 − s)/T of a driven wheel; `None` where the torque is not positive
/// (the wheel is not driving, so the ratio has no meaning). The one definition used for
/// predictions and for measured runs alike.
pub fn tractive_efficiency(
    drawbar_n: f64,
    torque_nm: f64,
    radius_m: f64,
    slip: f64,
) -> Option<f64> {
    (torque_nm > 0.0).then(|| drawbar_n * radius_m * (1.0 - slip) / torque_nm)
}

/// Rolling resistance T/r − DP, N: the part of the driving force the soil absorbs.
pub fn rolling_resistance_n(torque_nm: f64, radius_m: f64, drawbar_n: f64) -> f64 {
    torque_nm / radius_m - drawbar_n
}

/// One point of a batch: a model, a wheel and an operating point.
#[derive(Debug, Clone, Copy)]
pub struct Job<'a> {
    /// The model (soil state) to use.
    pub model: &'a Model,
    /// The wheel.
    pub wheel: Wheel,
    /// The operating point.
    pub point: OperatingPoint,
}

/// Solve many points in parallel across cores, results in input order.
pub fn solve_batch(jobs: &[Job<'_>]) -> Vec<Solve> {
    jobs.par_iter()
        .with_min_len(64)
        .map(|j| j.model.solve(&j.wheel, &j.point))
        .collect()
}
