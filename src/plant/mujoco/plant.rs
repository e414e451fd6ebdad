//! The MuJoCo plant: the model of [`super::mjcf`] stepped by MuJoCo 3.17 (through `mujoco-rs`).
//!
//! * **kinematic drive** (the default): the joint rates are prescribed. When the command
//!   changes, the joint-only impulse `dv_root = -M_rr^-1 M_rj (u - qvel_j)` from MuJoCo's own
//!   mass matrix (`mj_fullM`) keeps the free joint's generalized momentum, and `qvel_j = u`.
//!   Within the sample the joint accelerations must stay zero:
//!   - `euler` / `implicitfast`: at every MuJoCo step the impulse again (round-off only), then
//!     the joint forces `qfrc_applied_j = M_jr a_r + c_j` with `a_r = -M_rr^-1 c_r` (MuJoCo's
//!     bias forces `c`), which make the joint accelerations zero, then `mj_step`: first order;
//!   - `rk4`: MuJoCo's own RK4 holds `qfrc_applied` over its stages and is only second order
//!     here (`shared/ENGINE-NOTES.md`), so the plant runs a fourth-order Runge-Kutta-Munthe-Kaas
//!     step of its own over MuJoCo's forward dynamics: at each stage MuJoCo's `M` and `c` at the
//!     stage configuration with the joint rates held give `a_r = -M_rr^-1 c_r`; the object's
//!     attitude is integrated on SO(3) as the analytic plant's (`R = exp(theta) R0`,
//!     `theta' = dexp^-1_theta(w)`), the joints exactly (`q = q0 + t u`).
//! * **motor drive**: a velocity actuator per joint (`tau = kv (u - qdot)`), `ctrl = u`, stepped
//!   by `mj_step` with the chosen integrator (MuJoCo's RK4 for `rk4`).
//!
//! MuJoCo's free joint carries the linear velocity of the body frame's origin (world axes) and
//! the angular velocity in the body's own axes; the frame sits at the object's centre of mass,
//! so the first is the object's centre-of-mass velocity. The timestep lives in the model: a
//! sample of another length (a probe) recompiles the model at that timestep, the state copied.

use super::mjcf::{mjcf, Names};
use super::settings::{Integrator, MujocoSettings};
use crate::algorithms::kinematics::Kinematics;
use crate::algorithms::momentum::total_momentum;
use crate::algorithms::NumericError;
use crate::model::System;
use crate::plant::rapier::JointDrive;
use crate::plant::{Plant, PlantError, PlantKind, Probe, Readings};
use crate::se3::{dexp_inv, exp};
use crate::state::{State, Twist};
use mujoco_rs::prelude::*;
use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix6, Matrix6xX, Quaternion, Translation3, UnitQuaternion,
    Vector3, Vector6,
};
use std::sync::Arc;

/// The MuJoCo plant.
#[derive(Clone)]
pub struct MujocoPlant {
    sys: System,
    spec: MujocoSettings,
    data: MjData<Arc<MjModel>>,
    /// The timestep the model was compiled with \[s\].
    timestep: f64,
    /// The object's centre of mass in its frame: MuJoCo's root frame sits there.
    root_com: Vector3<f64>,
    /// Address in `qpos` and in `qvel` of each model joint's coordinate.
    qpos_adr: Vec<usize>,
    dof_adr: Vec<usize>,
    /// MuJoCo body id of each model body.
    body_id: Vec<usize>,
    /// The joint rates held (the last command).
    u: DVector<f64>,
    /// `mj_fullM`'s output, `nv * nv`.
    mass: Vec<f64>,
    time: f64,
}

/// The free joint's acceleration with the joint rates held, and the `M` and `c` it came from.
type RootAcceleration = (Vector6<f64>, DMatrix<f64>, DVector<f64>);

/// A stage's rates: the centre of mass's velocity, the world angular velocity and the free
/// joint's acceleration.
type StageRates = (Vector3<f64>, Vector3<f64>, Vector6<f64>);

/// Builds the MuJoCo model and its data at `timestep`.
fn compile(
    sys: &System,
    spec: &MujocoSettings,
    timestep: f64,
) -> Result<MjData<Arc<MjModel>>, String> {
    let model = MjModel::from_xml_string(&mjcf(sys, spec, timestep)).map_err(|e| e.to_string())?;
    MjData::try_new(Arc::new(model)).map_err(|e| e.to_string())
}

impl MujocoPlant {
    /// Builds the MuJoCo model of `sys` at the configuration `initial`, at rest.
    pub fn new(sys: &System, initial: &State, spec: &MujocoSettings) -> Result<Self, PlantError> {
        let fail = |reason: String| PlantError::Build {
            plant: super::MUJOCO.name,
            reason,
        };
        if spec.drive == JointDrive::Motor {
            if let Some(j) = (0..sys.dof()).find(|&j| sys.moves_no_mass(j)) {
                return Err(fail(format!(
                    "joint '{}' moves only massless bodies: with drive = motor its velocity \
                     actuator drives no inertia; use drive = kinematic",
                    sys.joints[j].name
                )));
            }
        }
        // A placeholder timestep: the first `advance` compiles at its own.
        let timestep = 1e-3;
        let data = compile(sys, spec, timestep).map_err(fail)?;
        let model = data.model();
        let id = |kind: MjtObjBase, name: String| {
            model
                .name_to_id(kind, &name)
                .ok_or_else(|| fail(format!("MuJoCo lost '{name}'")))
        };
        let mut qpos_adr = Vec::with_capacity(sys.dof());
        let mut dof_adr = Vec::with_capacity(sys.dof());
        for j in 0..sys.dof() {
            let k = id(MjtObjBase::mjOBJ_JOINT, Names::joint(j))?;
            qpos_adr.push(model.jnt_qposadr()[k] as usize);
            dof_adr.push(model.jnt_dofadr()[k] as usize);
        }
        let body_id = (0..sys.bodies.len())
            .map(|b| id(MjtObjBase::mjOBJ_BODY, Names::body(b)))
            .collect::<Result<Vec<_>, _>>()?;
        let root = id(MjtObjBase::mjOBJ_JOINT, "root".into())?;
        if model.jnt_qposadr()[root] != 0 || model.jnt_dofadr()[root] != 0 {
            return Err(fail("the free joint is not MuJoCo's first".into()));
        }
        let nv = model.ffi().nv as usize;
        if nv != 6 + sys.dof() {
            return Err(fail(format!(
                "MuJoCo has {nv} degrees of freedom, the system {}",
                6 + sys.dof()
            )));
        }
        let mut plant = Self {
            sys: sys.clone(),
            spec: *spec,
            data,
            timestep,
            root_com: sys.bodies[0].com,
            qpos_adr,
            dof_adr,
            body_id,
            u: DVector::zeros(sys.dof()),
            mass: vec![0.0; nv * nv],
            time: 0.0,
        };
        plant.set_configuration(initial);
        plant.data.qvel_mut().fill(0.0);
        plant.refresh();
        Ok(plant)
    }

    /// Writes the root pose and the joint coordinates of `state` into `qpos`.
    fn set_configuration(&mut self, state: &State) {
        let root = state.root * Translation3::from(self.root_com);
        let q = root.rotation.quaternion();
        let qpos = self.data.qpos_mut();
        qpos[..3].copy_from_slice(root.translation.vector.as_slice());
        qpos[3..7].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        for (j, &a) in self.qpos_adr.iter().enumerate() {
            qpos[a] = state.q[j];
        }
    }

    /// MuJoCo's position and velocity stages at the current `qpos`, `qvel`: the mass matrix,
    /// the bias forces and the body Jacobians current.
    fn refresh(&mut self) {
        self.data.fwd_position();
        self.data.fwd_velocity();
    }

    /// The dense mass matrix `M` and bias forces `c` of the last [`Self::refresh`].
    fn mass_and_bias(&mut self) -> (DMatrix<f64>, DVector<f64>) {
        let nv = 6 + self.sys.dof();
        // The buffer is nv * nv by construction.
        let _ = self.data.full_m(&mut self.mass);
        (
            DMatrix::from_row_slice(nv, nv, &self.mass),
            DVector::from_column_slice(self.data.qfrc_bias()),
        )
    }

    /// `M_rr` of the free joint, factored.
    fn root_block(
        &self,
        m: &DMatrix<f64>,
    ) -> Result<nalgebra::Cholesky<f64, nalgebra::U6>, PlantError> {
        let mrr: Matrix6<f64> = m.fixed_view::<6, 6>(0, 0).into_owned();
        mrr.cholesky().ok_or(PlantError::Numeric {
            plant: self.name(),
            time: self.time,
            source: NumericError::Singular {
                what: "MuJoCo's M_rr",
                condition: f64::INFINITY,
            },
        })
    }

    /// `M_rj x` for a vector of joint values `x` (joint order of the model).
    fn mrj(&self, m: &DMatrix<f64>, x: &DVector<f64>) -> Vector6<f64> {
        let mut out = Vector6::zeros();
        for (j, &d) in self.dof_adr.iter().enumerate() {
            for r in 0..6 {
                out[r] += m[(r, d)] * x[j];
            }
        }
        out
    }

    /// The joint-only impulse: `dv_root = -M_rr^-1 M_rj (u - qvel_j)`, then `qvel_j = u` (needs
    /// a current [`Self::refresh`]).
    fn impulse(&mut self) -> Result<(), PlantError> {
        let qvel = self.data.qvel();
        let du = DVector::from_fn(self.sys.dof(), |j, _| self.u[j] - qvel[self.dof_adr[j]]);
        if du.iter().all(|&x| x == 0.0) {
            return Ok(());
        }
        let (m, _) = self.mass_and_bias();
        let dv = self.root_block(&m)?.solve(&-self.mrj(&m, &du));
        let (u, dofs) = (self.u.clone(), self.dof_adr.clone());
        let qvel = self.data.qvel_mut();
        for r in 0..6 {
            qvel[r] += dv[r];
        }
        // Assigned, not incremented: the held rate is the command to the last bit.
        for (j, &d) in dofs.iter().enumerate() {
            qvel[d] = u[j];
        }
        Ok(())
    }

    /// The free joint's acceleration with the joint rates held: `a_r = -M_rr^-1 c_r` (needs a
    /// current [`Self::refresh`]), and `M` and `c`.
    fn root_acceleration(&mut self) -> Result<RootAcceleration, PlantError> {
        let (m, c) = self.mass_and_bias();
        let cr: Vector6<f64> = c.fixed_rows::<6>(0).into_owned();
        let a = self.root_block(&m)?.solve(&-cr);
        Ok((a, m, c))
    }

    /// One MuJoCo step with the kinematic drive's forces: the impulse, then
    /// `qfrc_applied_j = M_jr a_r + c_j` (zero joint acceleration), then `mj_step`.
    fn kinematic_mj_step(&mut self) -> Result<(), PlantError> {
        self.refresh();
        self.impulse()?;
        self.refresh();
        let (a, m, c) = self.root_acceleration()?;
        let dofs = self.dof_adr.clone();
        let f = self.data.qfrc_applied_mut();
        f.fill(0.0);
        for &d in &dofs {
            f[d] = (0..6).map(|r| m[(d, r)] * a[r]).sum::<f64>() + c[d];
        }
        self.data.step();
        Ok(())
    }

    /// The derivative of the free joint's state at a stage: the velocity of the centre of mass,
    /// the world angular velocity and the free joint's acceleration, MuJoCo's forward dynamics
    /// at `(x, R, q)` with the root velocity `v` (MuJoCo's form) and the joint rates held.
    fn stage(
        &mut self,
        x: &Vector3<f64>,
        r: &UnitQuaternion<f64>,
        q: &DVector<f64>,
        v: &Vector6<f64>,
    ) -> Result<StageRates, PlantError> {
        self.write_state(x, r, q, v);
        self.refresh();
        let (a, _, _) = self.root_acceleration()?;
        let w = r * Vector3::new(v[3], v[4], v[5]);
        Ok((Vector3::new(v[0], v[1], v[2]), w, a))
    }

    /// One fourth-order Runge-Kutta-Munthe-Kaas step of `h` with the joint rates held: the
    /// object's position and its free-joint velocity by classical RK4, its attitude as
    /// `exp(theta) R0` with `theta' = dexp^-1_theta(w)`, the joints exactly.
    fn rk4_step(&mut self, h: f64) -> Result<(), PlantError> {
        self.refresh();
        self.impulse()?;
        let qpos = self.data.qpos();
        let x0 = Vector3::new(qpos[0], qpos[1], qpos[2]);
        let r0 =
            UnitQuaternion::from_quaternion(Quaternion::new(qpos[3], qpos[4], qpos[5], qpos[6]));
        let q0 = DVector::from_fn(self.sys.dof(), |j, _| qpos[self.qpos_adr[j]]);
        let v0 = Vector6::from_column_slice(&self.data.qvel()[..6]);
        let u = self.u.clone();
        let mut dx = [Vector3::zeros(); 4];
        let mut dth = [Vector3::zeros(); 4];
        let mut dv = [Vector6::zeros(); 4];
        for s in 0..4 {
            let c = match s {
                0 => 0.0,
                1 | 2 => 0.5,
                _ => 1.0,
            };
            let (x, th, v) = if s == 0 {
                (x0, Vector3::zeros(), v0)
            } else {
                (
                    x0 + c * h * dx[s - 1],
                    c * h * dth[s - 1],
                    v0 + c * h * dv[s - 1],
                )
            };
            let q = &q0 + c * h * &u;
            let (lin, w, a) = self.stage(&x, &(exp(&th) * r0), &q, &v)?;
            dx[s] = lin;
            dth[s] = dexp_inv(&th, &w);
            dv[s] = a;
        }
        let mix = |k: &[Vector3<f64>; 4]| (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3]) * (h / 6.0);
        let x = x0 + mix(&dx);
        let r = exp(&mix(&dth)) * r0;
        let v = v0 + (dv[0] + 2.0 * dv[1] + 2.0 * dv[2] + dv[3]) * (h / 6.0);
        let q = &q0 + h * &u;
        self.write_state(&x, &r, &q, &v);
        Ok(())
    }

    /// Puts the object's position `x`, attitude `r` and free-joint velocity `v`, the joints'
    /// coordinates `q` and their held rates into MuJoCo's state (`qpos`, `qvel`).
    fn write_state(
        &mut self,
        x: &Vector3<f64>,
        r: &UnitQuaternion<f64>,
        q: &DVector<f64>,
        v: &Vector6<f64>,
    ) {
        let rq = r.quaternion();
        let qpos = self.data.qpos_mut();
        qpos[..3].copy_from_slice(x.as_slice());
        qpos[3..7].copy_from_slice(&[rq.w, rq.i, rq.j, rq.k]);
        for (j, &a) in self.qpos_adr.iter().enumerate() {
            qpos[a] = q[j];
        }
        let qvel = self.data.qvel_mut();
        qvel[..6].copy_from_slice(v.as_slice());
        for (j, &d) in self.dof_adr.iter().enumerate() {
            qvel[d] = self.u[j];
        }
    }

    /// Recompiles the model at timestep `h` when it differs from the compiled one, the state
    /// (positions, velocities, controls) copied across.
    fn ensure_timestep(&mut self, h: f64) -> Result<(), PlantError> {
        if h == self.timestep {
            return Ok(());
        }
        let mut data = compile(&self.sys, &self.spec, h).map_err(|reason| PlantError::Build {
            plant: super::MUJOCO.name,
            reason,
        })?;
        data.qpos_mut().copy_from_slice(self.data.qpos());
        data.qvel_mut().copy_from_slice(self.data.qvel());
        data.ctrl_mut().copy_from_slice(self.data.ctrl());
        self.data = data;
        self.timestep = h;
        Ok(())
    }

    /// The free joint's pose: the pose of the object's centre of mass, object axes.
    fn root_pose(&self) -> Isometry3<f64> {
        let p = self.data.qpos();
        Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(p[3], p[4], p[5], p[6])),
        )
    }

    /// The object map of MuJoCo's own mass matrix at the current configuration:
    /// `-M_rr^-1 M_rj`, each column the object's twist (centre-of-mass velocity, world angular
    /// velocity) per unit rate of one joint under zero momentum of the free joint. No
    /// integration is in it: it is the engine's model of the robot alone.
    pub fn engine_object_map(&self) -> Result<Matrix6xX<f64>, PlantError> {
        let mut scratch = self.clone();
        scratch.refresh();
        let (m, _) = scratch.mass_and_bias();
        let chol = scratch.root_block(&m)?;
        let r = self.root_pose().rotation;
        let mut out = Matrix6xX::zeros(self.sys.dof());
        for j in 0..self.sys.dof() {
            let mut e = DVector::zeros(self.sys.dof());
            e[j] = 1.0;
            let col = chol.solve(&-scratch.mrj(&m, &e));
            let w = r * Vector3::new(col[3], col[4], col[5]);
            for i in 0..3 {
                out[(i, j)] = col[i];
                out[(3 + i, j)] = w[i];
            }
        }
        Ok(out)
    }

    /// Each model body's twist (centre-of-mass velocity, angular velocity, world frame), from
    /// MuJoCo's own Jacobian of the body's centre of mass at the current state.
    pub fn body_twists(&self) -> Vec<Twist> {
        let qvel = DVector::from_column_slice(self.data.qvel());
        let nv = qvel.len();
        self.body_id
            .iter()
            .map(|&b| {
                let (jp, jr) = self.data.jac_body_com(true, true, b);
                let jp = DMatrix::from_row_slice(3, nv, &jp);
                let jr = DMatrix::from_row_slice(3, nv, &jr);
                Twist {
                    linear: Vector3::from_column_slice((jp * &qvel).as_slice()),
                    angular: Vector3::from_column_slice((jr * &qvel).as_slice()),
                }
            })
            .collect()
    }

    /// The settings.
    pub fn settings(&self) -> &MujocoSettings {
        &self.spec
    }
}

impl Plant for MujocoPlant {
    fn kind(&self) -> &'static PlantKind {
        &super::MUJOCO
    }

    fn system(&self) -> &System {
        &self.sys
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn state(&self) -> State {
        let root = self.root_pose() * Translation3::from(-self.root_com);
        let qpos = self.data.qpos();
        State::new(
            root,
            DVector::from_fn(self.sys.dof(), |j, _| qpos[self.qpos_adr[j]]),
        )
    }

    fn apply(&mut self, qdot: &DVector<f64>) -> Result<(), PlantError> {
        crate::plant::check_rates(self.name(), qdot, self.sys.dof())?;
        self.u.copy_from(qdot);
        match self.spec.drive {
            JointDrive::Kinematic => {
                self.refresh();
                self.impulse()?;
                self.refresh();
            }
            JointDrive::Motor => self.data.ctrl_mut().copy_from_slice(qdot.as_slice()),
        }
        Ok(())
    }

    fn advance(&mut self, dt: f64) -> Result<(), PlantError> {
        let n = self.spec.substeps;
        let h = dt / n as f64;
        self.ensure_timestep(h)?;
        for _ in 0..n {
            match (self.spec.drive, self.spec.integrator) {
                (JointDrive::Kinematic, Integrator::Rk4) => self.rk4_step(h)?,
                (JointDrive::Kinematic, _) => self.kinematic_mj_step()?,
                (JointDrive::Motor, _) => self.data.step(),
            }
        }
        self.time += dt;
        self.refresh();
        if !self.data.qvel().iter().all(|x| x.is_finite()) {
            return Err(PlantError::NotFinite {
                plant: self.name(),
                time: self.time,
            });
        }
        crate::plant::check_state(self.name(), &self.state(), self.time)
    }

    fn readings(&self) -> Readings {
        let state = self.state();
        let qvel = DVector::from_column_slice(self.data.qvel());
        let twists = self.body_twists();
        let kin = Kinematics::of(&self.sys, &state);
        Readings {
            joint_rates: DVector::from_fn(self.sys.dof(), |j, _| qvel[self.dof_adr[j]]),
            object_twist: twists[0],
            momentum: total_momentum(&self.sys, &kin, &twists),
            state,
            joint_slip: 0.0,
        }
    }

    fn probe(&self, joint: usize, rate: f64, dt: f64) -> Option<Result<Probe, PlantError>> {
        let mut clone = self.clone();
        clone.data.qvel_mut().fill(0.0);
        clone.u.fill(0.0);
        clone.data.ctrl_mut().fill(0.0);
        Some(crate::plant::run_probe(&mut clone, joint, rate, dt))
    }

    fn model_object_map(&self) -> Option<Result<Matrix6xX<f64>, PlantError>> {
        Some(self.engine_object_map())
    }
}
