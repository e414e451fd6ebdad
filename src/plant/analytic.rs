//! The analytic plant: joint rates held over each sample, joint coordinates integrated exactly
//! (they are linear in time under a zero-order hold), and the object's pose integrated from
//! momentum conservation, `(v0, w0) = -H_s^-1 H_m qdot` (Eq. 4), with a fourth-order
//! Runge-Kutta-Munthe-Kaas step on SO(3) for the attitude (kept a unit quaternion by
//! construction) and classical RK4 for the object's centre of mass.
//!
//! The map of Eq. 4 is invariant under translation and covariant under rotation: the twist at
//! attitude `R` is `R` times the twist evaluated with the object frame at the identity (the
//! object-frame twist), which depends on the joint coordinates alone. So the kinematics and
//! composites are computed once per distinct joint configuration of a step: the middle
//! (shared by the second and third stages) and the end, which is kept as the next step's start
//! (there only the held rates' momentum is summed again): `2 substeps` kinematics passes per
//! sample instead of `4 substeps`. The covariance is what the suite's
//! `gjm_is_covariant_under_rigid_motion_of_the_scene` checks.

use super::{Plant, PlantError, PlantKind, Readings, Role, Sizing};
use crate::algorithms::gjm::{
    object_twist, object_twist_prepared, prepare_configuration, GjmWorkspace,
};
use crate::algorithms::kinematics::{body_twists, forward_kinematics, Kinematics};
use crate::algorithms::momentum::total_momentum;
use crate::model::System;
use crate::se3::{dexp_inv, exp};
use crate::state::{State, Twist};
use nalgebra::{DVector, Isometry3, Point3, Translation3, Vector3};

/// The analytic momentum-conserving stepper: the reference.
pub static ANALYTIC: PlantKind = PlantKind {
    name: "analytic",
    description: "the analytic stepper: joint rates held, object pose from momentum conservation",
    role: Role::Reference,
    build: |sys, initial, s| Ok(Box::new(AnalyticPlant::new(sys, initial, &s.analytic))),
    settings: |s| serde_json::json!({ "substeps": s.analytic.substeps }),
    substeps: |s| s.analytic.substeps,
    set_substeps: |s, n| s.analytic.substeps = n,
    sizing: Sizing::Fixed {
        why: "the reference: its substeps are its own setting",
        auto: |_| false,
    },
};

/// Settings of the analytic plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct AnalyticSettings {
    /// RK4 (Munthe-Kaas on the attitude) steps per sample.
    pub substeps: usize,
}

impl Default for AnalyticSettings {
    fn default() -> Self {
        Self { substeps: 4 }
    }
}

/// The analytic momentum-conserving plant. Every buffer is sized at construction: a sample
/// (`apply`, `advance`) allocates nothing.
#[derive(Debug, Clone)]
pub struct AnalyticPlant {
    sys: System,
    state: State,
    qdot: DVector<f64>,
    time: f64,
    substeps: usize,
    kin: Kinematics,
    ws: GjmWorkspace,
    /// The configuration at which a stage of the step is evaluated.
    stage: State,
    /// Joint coordinates at the middle and the end of a step.
    q_half: DVector<f64>,
    q_end: DVector<f64>,
    /// Whether `kin` and `ws` hold the object-frame kinematics and composites of `state.q`
    /// (the last step's end stage): then a step's first stage needs only the held rates.
    start_prepared: bool,
}

impl AnalyticPlant {
    /// A plant at `initial`, at rest, taking `settings.substeps` RK4 steps per
    /// [`Plant::advance`].
    pub fn new(sys: &System, initial: &State, settings: &AnalyticSettings) -> Self {
        Self {
            sys: sys.clone(),
            state: initial.clone(),
            qdot: DVector::zeros(sys.dof()),
            time: 0.0,
            substeps: settings.substeps.max(1),
            kin: Kinematics::new(sys),
            ws: GjmWorkspace::new(sys),
            stage: initial.clone(),
            q_half: initial.q.clone(),
            q_end: initial.q.clone(),
            start_prepared: false,
        }
    }

    /// The object-frame twist `(v0, w0)` at the stage's joint coordinates (already in
    /// `self.stage.q`) for the held joint rates: the object frame at the identity, where the
    /// twist at attitude `R` is `R` times this one.
    fn object_frame_twist(&mut self) -> Result<(Vector3<f64>, Vector3<f64>), PlantError> {
        self.stage.root = Isometry3::identity();
        forward_kinematics(&self.sys, &self.stage, &mut self.kin);
        prepare_configuration(&self.sys, &self.kin, &mut self.ws).map_err(|source| {
            PlantError::Numeric {
                plant: ANALYTIC.name,
                time: self.time,
                source,
            }
        })?;
        Ok(self.prepared_twist())
    }

    /// The object-frame twist for the held rates at the configuration `kin` and `ws` were
    /// last prepared for.
    fn prepared_twist(&self) -> (Vector3<f64>, Vector3<f64>) {
        let tw = object_twist_prepared(&self.sys, &self.kin, &self.qdot, &self.ws);
        (
            Vector3::new(tw[0], tw[1], tw[2]),
            Vector3::new(tw[3], tw[4], tw[5]),
        )
    }

    /// One RKMK4 step of length `h`: the stages' world twists are the object-frame twists at
    /// the start, middle and end configurations rotated to each stage's attitude.
    fn rk4(&mut self, h: f64) -> Result<(), PlantError> {
        let com_local = self.sys.bodies[0].com;
        let r0 = self.state.root.rotation;
        let c0 = self
            .state
            .root
            .transform_point(&Point3::from(com_local))
            .coords;
        for j in 0..self.qdot.len() {
            let (q, qd) = (self.state.q[j], self.qdot[j]);
            self.q_half[j] = q + qd * (0.5 * h);
            self.q_end[j] = q + qd * h;
        }

        let (vb1, wb1) = if self.start_prepared {
            self.prepared_twist()
        } else {
            self.stage.q.copy_from(&self.state.q);
            self.object_frame_twist()?
        };
        self.start_prepared = false;
        let (v1, w1) = (r0 * vb1, r0 * wb1);
        let k1 = w1;
        let u2 = k1 * (0.5 * h);
        self.stage.q.copy_from(&self.q_half);
        let (vbh, wbh) = self.object_frame_twist()?;
        let r2 = exp(&u2) * r0;
        let (v2, w2) = (r2 * vbh, r2 * wbh);
        let k2 = dexp_inv(&u2, &w2);
        let u3 = k2 * (0.5 * h);
        let r3 = exp(&u3) * r0;
        let (v3, w3) = (r3 * vbh, r3 * wbh);
        let k3 = dexp_inv(&u3, &w3);
        let u4 = k3 * h;
        self.stage.q.copy_from(&self.q_end);
        let (vb4, wb4) = self.object_frame_twist()?;
        let r4 = exp(&u4) * r0;
        let (v4, w4) = (r4 * vb4, r4 * wb4);
        let k4 = dexp_inv(&u4, &w4);

        let rot = exp(&((k1 + 2.0 * k2 + 2.0 * k3 + k4) * (h / 6.0))) * r0;
        let c = c0 + (v1 + 2.0 * v2 + 2.0 * v3 + v4) * (h / 6.0);
        let origin = c - rot * com_local;
        self.state.root = Isometry3::from_parts(Translation3::from(origin), rot);
        self.state.q.copy_from(&self.q_end);
        // The end configuration is the next step's start: `kin` and `ws` are prepared for it.
        self.start_prepared = true;
        Ok(())
    }

    /// The kinematics of the current state and every body's twist (velocity of each centre of
    /// mass, angular velocity), from one forward-kinematics pass.
    pub fn kinematics_and_twists(&self) -> (Kinematics, Vec<Twist>) {
        let mut ws = self.ws.clone();
        let kin = Kinematics::of(&self.sys, &self.state);
        // H_s is the locked inertia of the whole system, invertible for positive masses; should it
        // ever fail, NaN readings make the failure visible downstream.
        let tw = object_twist(&self.sys, &kin, &self.qdot, &mut ws)
            .unwrap_or_else(|_| nalgebra::Vector6::from_element(f64::NAN));
        let twists = body_twists(
            &self.sys,
            &kin,
            &Twist::from_slice(tw.as_slice()),
            &self.qdot,
        );
        (kin, twists)
    }
}

impl Plant for AnalyticPlant {
    fn kind(&self) -> &'static PlantKind {
        &ANALYTIC
    }

    fn system(&self) -> &System {
        &self.sys
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn state(&self) -> State {
        self.state.clone()
    }

    fn apply(&mut self, qdot: &DVector<f64>) -> Result<(), PlantError> {
        super::check_rates(self.name(), qdot, self.sys.dof())?;
        self.qdot.copy_from(qdot);
        Ok(())
    }

    fn advance(&mut self, dt: f64) -> Result<(), PlantError> {
        let h = dt / self.substeps as f64;
        for _ in 0..self.substeps {
            self.rk4(h)?;
        }
        self.time += dt;
        super::check_state(self.name(), &self.state, self.time)
    }

    fn readings(&self) -> Readings {
        let (kin, twists) = self.kinematics_and_twists();
        Readings {
            joint_rates: self.qdot.clone(),
            object_twist: twists[0],
            momentum: total_momentum(&self.sys, &kin, &twists),
            state: self.state.clone(),
            joint_slip: 0.0,
        }
    }

    fn probe(&self, joint: usize, rate: f64, dt: f64) -> Option<Result<super::Probe, PlantError>> {
        let mut clone = self.clone();
        Some(super::run_probe(&mut clone, joint, rate, dt))
    }
}
