//! Derivatives of the solved sinkage, drawbar pull and torque with respect to the model's
//! named parameters, by implicit differentiation through the vertical load balance.
//!
//! At the solved sinkage z* the load balance W(z*, p) = W_target holds, so
//! dz/dp = −(∂W/∂p)/(∂W/∂z) and, for F = drawbar pull or torque, dF/dp = ∂F/∂p + ∂F/∂z·dz/dp.
//! The partial derivatives are taken at fixed z (no re-solve). ∂/∂p goes through the rim
//! strips' constants (k_eq, c_eff, tan φ, 1/K, n, θm/θ1, …): the constants of the models at
//! p ± h are differenced, which costs no quadrature, and the forces are differentiated along
//! those directions in one forward-mode pass of the quadrature for all parameters at once. A parameter that moves the strips themselves (the
//! crown of `wheel_shape` on a drum) is differenced through whole force evaluations instead.
//! ∂/∂z is one more direction of the same pass (the contact angles and the nodes follow the
//! sinkage), except on a crowned drum, whose strips move with it: there it is a difference of
//! [`Model::forces`].
//! Either way the steps are central, relative to the parameter's scale, and second-order
//! one-sided where a central step would leave the parameter's bounds or break a linear
//! constraint (e.g. b0 = 0 at its upper bound).

use crate::error::ModelError;
use crate::params::Param;
use crate::solver::{Forces, Model, Prediction, Solve};
use crate::wheel::{OperatingPoint, Wheel};

/// Relative step of the parameter differences (of the parameter's scale, see [`param_scale`]).
pub const PARAM_STEP: f64 = 1e-5;
/// Relative step of the sinkage difference (of z*).
pub const SINKAGE_STEP: f64 = 1e-6;

/// Derivatives at one operating point, per unit of each named parameter, in `names` order.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// The converged prediction the derivatives belong to.
    pub base: Prediction,
    /// ∂(sinkage, m)/∂param.
    pub d_sinkage_m: Vec<f64>,
    /// ∂(drawbar pull, N)/∂param.
    pub d_drawbar_n: Vec<f64>,
    /// ∂(torque, N·m)/∂param.
    pub d_torque_nm: Vec<f64>,
}

/// Why sensitivities could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensitivityError {
    /// The solve at the model's own parameters did not converge (the outcome is carried).
    #[error("the base solve did not converge: {0}")]
    NotConverged(Solve),
    /// A name that is not a parameter of the model.
    #[error(transparent)]
    UnknownParameter(ModelError),
    /// The parameter cannot be moved either way without a constructor refusing the model
    /// (only possible when its admissible range has no width); carries the refusal.
    #[error("parameter `{name}` cannot be varied: {source}")]
    Pinned {
        /// The parameter.
        name: String,
        /// The constructor's refusal of the step.
        source: ModelError,
    },
}

/// The scale a parameter's difference step is relative to: |value|, but at least
/// [`SCALE_FLOOR`] of the parameter's range: its [`typical_range`] where one is set (kc,
/// kphi, c are unbounded above; K's bounds are far wider than its values), else the width of
/// its bounds. Without the floor a tiny non-zero value (kc = 1e-9) got a step that vanished in
/// the sums it enters (kc/b + kphi): a derivative of 0, or (a1 = 1e-13) 40 % off. Steps that
/// would leave the bounds or break a constraint are not taken (the difference turns
/// one-sided, see the module documentation).
pub fn param_scale(p: &Param) -> f64 {
    let range = typical_range(p.name).unwrap_or(p.max - p.min);
    if range.is_finite() {
        p.value.abs().max(SCALE_FLOOR * range)
    } else {
        p.value.abs().max(SCALE_FLOOR)
    }
}

/// Fraction of a parameter's range below which [`param_scale`] does not shrink with the
/// value: the step is then 1e-7 of the range, small against the range and large against the
/// rounding of the force sums.
pub const SCALE_FLOOR: f64 = 1e-2;

/// The span a parameter takes in practice where its bounds do not say (in its own unit): kc
/// 0..1e4 N/m^(n+1), kphi 0..1e7 N/m^(n+2), c 0..1000 Pa (lunar simulants: kc ≈ 1400, kphi
/// ≈ 8e5, c ≈ 170 Pa), K 0..0.1 m (bounds 0..1 m, values about 0.01 m).
pub fn typical_range(name: &str) -> Option<f64> {
    match name {
        "kc" => Some(1e4),
        "kphi" => Some(1e7),
        "c" => Some(1e3),
        "K" => Some(0.1),
        _ => None,
    }
}

/// (load, drawbar, torque) of a force evaluation.
fn triple(f: &Forces) -> Vec<f64> {
    vec![f.load_n, f.drawbar_n, f.torque_nm]
}

/// The derivative of `eval` at x from steps ±h, central when both sides are admissible, else
/// the second-order one-sided formula (3f(x) − 4f(x∓h) + f(x∓2h))/(±2h), element by element.
fn derivative<E>(
    mut eval: impl FnMut(f64) -> Result<Vec<f64>, E>,
    base: impl FnOnce() -> Vec<f64>,
    h: f64,
) -> Result<Vec<f64>, E> {
    let plus = eval(h);
    let minus = eval(-h);
    let combine = |a: &[f64], b: &[f64], c: &[f64], wa: f64, wb: f64, wc: f64, d: f64| {
        (0..a.len())
            .map(|i| (wa * a[i] + wb * b[i] + wc * c[i]) / d)
            .collect()
    };
    match (plus, minus) {
        (Ok(p), Ok(m)) => Ok(combine(&p, &m, &m, 1.0, -1.0, 0.0, 2.0 * h)),
        // One-sided; first order where even the second step is refused (a range narrower
        // than 2h).
        (Ok(p), Err(_)) => Ok(match eval(2.0 * h) {
            Ok(p2) => combine(&base(), &p, &p2, -3.0, 4.0, -1.0, 2.0 * h),
            Err(_) => combine(&base(), &p, &p, -1.0, 1.0, 0.0, h),
        }),
        (Err(_), Ok(m)) => Ok(match eval(-2.0 * h) {
            Ok(m2) => combine(&base(), &m, &m2, 3.0, -4.0, 1.0, 2.0 * h),
            Err(_) => combine(&base(), &m, &m, 1.0, -1.0, 0.0, h),
        }),
        (Err(e), Err(_)) => Err(e),
    }
}

/// Which partial derivatives of one [`Model::sensitivities_at`] went through the tangent pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct PartialsTaken {
    /// Parameters whose partials came from the tangent pass (the others from force
    /// differences).
    #[cfg_attr(not(test), allow(dead_code))]
    pub parameters_by_tangents: usize,
    /// Whether ∂/∂z did.
    #[cfg_attr(not(test), allow(dead_code))]
    pub sinkage_by_tangents: bool,
}

/// How the partial derivatives of the forces with respect to one parameter are taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Partials {
    /// Through the strips' constants where the parameter leaves the strips in place (every
    /// parameter but the crown's of `wheel_shape`): the constants are differenced (cheap, no
    /// quadrature) and the forces differentiated along them in one forward-mode pass of the
    /// quadrature for all such parameters ([`crate::solver::StripSet`]).
    Tangents,
    /// By differences of whole force evaluations for every parameter (the reference the
    /// tangents are tested against).
    #[cfg_attr(not(test), allow(dead_code))]
    Differences,
}

impl Model {
    /// Derivatives of sinkage, drawbar pull and torque at this operating point with respect to
    /// each of `names` (see [`Model::parameters`]), by implicit differentiation through the
    /// load balance (module [`crate::sensitivity`]). Costs one solve and one forward-mode pass
    /// of the quadrature, plus per parameter two (at a bound three) models and their strips; a
    /// parameter that moves the strips (a drum's crown) costs two force evaluations instead,
    /// and on a crowned drum ∂/∂z two more.
    pub fn sensitivities(
        &self,
        wheel: &Wheel,
        point: &OperatingPoint,
        names: &[&str],
    ) -> Result<Sensitivity, SensitivityError> {
        let solve = self.solve(wheel, point);
        let base = *solve
            .converged()
            .ok_or(SensitivityError::NotConverged(solve))?;
        self.sensitivities_at(wheel, point, &base, names)
    }

    /// [`Model::sensitivities`] at an already converged prediction of this model at this point
    /// (e.g. from a warm-started [`Model::solve_from`]), without solving again. The derivatives
    /// are taken at `base.sinkage_m`; a prediction of another model or point gives derivatives
    /// of a state that is not in balance.
    pub fn sensitivities_at(
        &self,
        wheel: &Wheel,
        point: &OperatingPoint,
        base: &Prediction,
        names: &[&str],
    ) -> Result<Sensitivity, SensitivityError> {
        self.sensitivities_with(wheel, point, base, names, Partials::Tangents)
            .map(|(s, _)| s)
    }

    /// [`Model::sensitivities_at`] with the partial derivatives taken the way `partials` says,
    /// and which way each went.
    pub(crate) fn sensitivities_with(
        &self,
        wheel: &Wheel,
        point: &OperatingPoint,
        base: &Prediction,
        names: &[&str],
        partials: Partials,
    ) -> Result<(Sensitivity, PartialsTaken), SensitivityError> {
        let base = *base;
        let params = self.parameters();
        let z = base.sinkage_m;
        // A base that is no state of contact (not a converged prediction) has no derivatives.
        if !(z.is_finite() && z > 0.0) {
            return Err(SensitivityError::NotConverged(Solve::IterationLimit(base)));
        }
        let at_z = || triple(&self.forces(wheel, point, z));
        let strips = self.strips_at(wheel, point, z);
        let constants = strips.constants();
        // ∂/∂z at fixed parameters: in the tangent pass where the strips follow the sinkage,
        // else by differences (one-sided only where z + h passes the rim radius).
        let d_z = if partials == Partials::Tangents && strips.follows_sinkage() {
            None
        } else {
            let hz = SINKAGE_STEP * z;
            Some(
                derivative(
                    |dz| {
                        let zz = z + dz;
                        if zz > 0.0 && zz <= wheel.radius_m() {
                            Ok(triple(&self.forces(wheel, point, zz)))
                        } else {
                            Err(())
                        }
                    },
                    at_z,
                    hz,
                )
                .map_err(|()| SensitivityError::NotConverged(Solve::IterationLimit(base)))?,
            )
        };
        // Per name: the index of its direction through the strips' constants, or its partial
        // derivatives from whole force evaluations.
        let mut ways: Vec<Result<usize, Vec<f64>>> = Vec::with_capacity(names.len());
        let mut directions = Vec::new();
        for &name in names {
            let p = params.iter().find(|p| p.name == name).ok_or_else(|| {
                SensitivityError::UnknownParameter(ModelError::UnknownParameter(name.to_string()))
            })?;
            let h = PARAM_STEP * param_scale(p);
            let stepped = |dp: f64| {
                let v = p.value + dp;
                if !p.bounds().contains(v) {
                    return Err(ModelError::OutOfRange {
                        name: p.name,
                        value: v,
                        expected: "inside the parameter's bounds",
                    });
                }
                self.with_parameters(&[(name, v)])
            };
            let pinned = |source| SensitivityError::Pinned {
                name: name.to_string(),
                source,
            };
            let mut moves_strips = partials == Partials::Differences;
            if !moves_strips {
                let d_c = derivative(
                    |dp| {
                        stepped(dp).map(|m| {
                            strips
                                .constants_if_placed_alike(&m.strips_at(wheel, point, z))
                                .unwrap_or_else(|| {
                                    moves_strips = true;
                                    constants.clone()
                                })
                        })
                    },
                    || constants.clone(),
                    h,
                )
                .map_err(pinned)?;
                if !moves_strips {
                    ways.push(Ok(directions.len()));
                    directions.push((d_c, 0.0));
                    continue;
                }
            }
            let d_p = derivative(
                |dp| stepped(dp).map(|m| triple(&m.forces(wheel, point, z))),
                at_z,
                h,
            )
            .map_err(pinned)?;
            ways.push(Err(d_p));
        }
        let taken = PartialsTaken {
            parameters_by_tangents: directions.len(),
            sinkage_by_tangents: d_z.is_none(),
        };
        if d_z.is_none() {
            directions.push((vec![0.0; constants.len()], 1.0));
        }
        let tangents = strips.tangents(&directions);
        let d_z = d_z.unwrap_or_else(|| tangents[directions.len() - 1].to_vec());
        let mut out = Sensitivity {
            base,
            d_sinkage_m: Vec::with_capacity(names.len()),
            d_drawbar_n: Vec::with_capacity(names.len()),
            d_torque_nm: Vec::with_capacity(names.len()),
        };
        for way in ways {
            let d_p = match way {
                Ok(k) => tangents[k].to_vec(),
                Err(d_p) => d_p,
            };
            let dz_dp = -d_p[0] / d_z[0];
            out.d_sinkage_m.push(dz_dp);
            out.d_drawbar_n.push(d_p[1] + d_z[1] * dz_dp);
            out.d_torque_nm.push(d_p[2] + d_z[2] * dz_dp);
        }
        Ok((out, taken))
    }
}
