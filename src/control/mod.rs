//! The discrete Resolved Motion Rate Control law (Eqs. 8-11) with the computation delay and
//! each robot's communication delay, built from a [`ControlConfig`].
//!
//! At sample `k` robot `r` evaluates `J*` at the object's current pose with its own joint angles
//! at `k` and every other robot's at `k - d_r` (Eqs. 10-11; clamped at 0), takes the
//! pseudo-inverse of the whole `m x n` matrix and keeps its own rows:
//!
//! `qdot_cmd(k) = pinv(J*) (nu_d(k+1) - Lambda e(k)) + (I - pinv(J*) J*) k_null`,
//! `e(k) = x_d(k) - x(k)`, `nu_d(k+1) = (x_d(k+1) - x_d(k)) / T`.
//!
//! The command computed at `k` is applied during `[k + d_c, k + d_c + 1)`; before any command
//! exists the applied rate is zero (`shared/paper-model.md`).

mod config;
mod course;
mod pinv;
mod task;

pub use config::{ControlConfig, NullSpace};
pub use course::{
    desired_rate_into, quintic, task_error, task_error_into, CourseSpec, DesiredCourse, TaskPose,
};
pub use pinv::{pseudo_inverse, Pinv, PinvError};
pub use task::TaskSpace;

use crate::algorithms::gjm::{gjm_into, GjmWorkspace, InterestPoint};
use crate::algorithms::kinematics::{forward_kinematics, rotation_jacobian, Kinematics};
use crate::algorithms::NumericError;
use crate::model::System;
use crate::se3;
use crate::state::State;
use nalgebra::{DMatrix, DVector, Matrix3xX, Matrix6xX, UnitQuaternion};

/// What the controller decided at one sample, in buffers the caller keeps from step to step.
#[derive(Debug, Clone)]
pub struct ControlOutput {
    /// The joint rates to hold over `[k, k+1)`: the command computed `d_c` samples ago.
    pub applied: DVector<f64>,
    /// The command computed at this sample from the state at `k` (each robot's own rows).
    pub computed: DVector<f64>,
    /// The task error `e(k)` in the task's rows (\[m\], \[rad\]).
    pub error: DVector<f64>,
    /// The desired task pose at `k`.
    pub desired: TaskPose,
    /// The measured task pose at `k`.
    pub actual: TaskPose,
    /// The smallest singular value of the `J*` each robot used, the lowest of them \[m or rad
    /// per rad\].
    pub sigma_min: f64,
}

impl ControlOutput {
    /// Buffers for the controller of `sys` under `cfg`.
    pub fn new(sys: &System, cfg: &ControlConfig) -> Self {
        let pose = TaskPose {
            position: nalgebra::Vector3::zeros(),
            attitude: UnitQuaternion::identity(),
        };
        Self {
            applied: DVector::zeros(sys.dof()),
            computed: DVector::zeros(sys.dof()),
            error: DVector::zeros(cfg.space.rows_count()),
            desired: pose,
            actual: pose,
            sigma_min: f64::INFINITY,
        }
    }
}

/// Why the controller stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// `J*` lost rank and damped least squares was not enabled.
    #[error(
        "J* is singular at t = {time:.3} s (robot '{robot}': smallest singular value {sigma:.3e} \
         < controller.min_singular_value = {limit:.3e}); set controller.damping > 0 for damped \
         least squares"
    )]
    Singular {
        /// Simulation time \[s\].
        time: f64,
        /// The robot whose law hit the singularity.
        robot: String,
        /// Its smallest singular value.
        sigma: f64,
        /// The configured limit.
        limit: f64,
    },
    /// The GJM could not be evaluated.
    #[error("at t = {time:.3} s: {source}")]
    Numeric {
        /// Simulation time \[s\].
        time: f64,
        /// What failed.
        source: NumericError,
    },
    /// The pseudo-inverse could not be formed (a non-finite state reached the controller).
    #[error("at t = {time:.3} s: robot '{robot}': {source}")]
    Pinv {
        /// Simulation time \[s\].
        time: f64,
        /// The robot whose law failed.
        robot: String,
        /// What failed.
        source: PinvError,
    },
    /// The state shown to the controller has the wrong number of joint coordinates.
    #[error("the state has {got} joint coordinates, the system has {expected}")]
    Size {
        /// Coordinates given.
        got: usize,
        /// Joints of the system.
        expected: usize,
    },
}

/// The RMRC controller of one plant: a copy of the law per robot, the delay lines, and the
/// desired course. It knows nothing of the plant it drives beyond the states it is shown. Every
/// buffer is sized at construction: a step allocates nothing.
#[derive(Debug, Clone)]
pub struct Controller {
    sys: System,
    cfg: ControlConfig,
    course: DesiredCourse,
    base_start: Vec<UnitQuaternion<f64>>,
    /// The states shown, a ring of `max communication delay + 1`; `steps` counts them.
    history: Vec<State>,
    /// The commands computed, a ring of `computation delay + 1`.
    pending: Vec<DVector<f64>>,
    steps: usize,
    /// Kinematics of the state shown at this sample: task pose, null-space term and, where a
    /// robot's view is the state itself, its J*.
    kin: Kinematics,
    /// Kinematics of a robot's mixed-time view when it differs from the state.
    view_kin: Kinematics,
    view: State,
    ws: GjmWorkspace,
    /// J* of the state itself (valid when `have_now`), and of a mixed view.
    j_now: Matrix6xX<f64>,
    j_view: Matrix6xX<f64>,
    /// The task rows of a J*, and its pseudo-inverse.
    jm: DMatrix<f64>,
    pinv: Pinv,
    rhs: DVector<f64>,
    y: DVector<f64>,
    qd: DVector<f64>,
    kn: DVector<f64>,
    tmp: DVector<f64>,
    jr: Matrix3xX<f64>,
}

impl Controller {
    /// The controller for `sys` under `cfg`, with the desired course starting at `initial`'s
    /// task pose.
    pub fn new(sys: &System, cfg: &ControlConfig, initial: &State) -> Self {
        let kin = Kinematics::of(sys, initial);
        let start = TaskPose::from_kinematics(&cfg.task, &kin);
        let base_start = sys
            .robots
            .iter()
            .map(|r| kin.pose[r.base].rotation)
            .collect();
        let n = sys.dof();
        let m = cfg.space.rows_count();
        let max_delay = cfg.communication_delays.iter().copied().max().unwrap_or(0);
        Self {
            course: DesiredCourse {
                start,
                spec: cfg.course,
            },
            base_start,
            history: vec![initial.clone(); max_delay + 1],
            pending: vec![DVector::zeros(n); cfg.computation_delay + 1],
            steps: 0,
            view_kin: kin.clone(),
            kin,
            view: initial.clone(),
            ws: GjmWorkspace::new(sys),
            j_now: Matrix6xX::zeros(n),
            j_view: Matrix6xX::zeros(n),
            jm: DMatrix::zeros(m, n),
            pinv: Pinv::new(m, n),
            rhs: DVector::zeros(m),
            y: DVector::zeros(m),
            qd: DVector::zeros(n),
            kn: DVector::zeros(n),
            tmp: DVector::zeros(n),
            jr: Matrix3xX::zeros(n),
            cfg: cfg.clone(),
            sys: sys.clone(),
        }
    }

    /// `J*` (6 x n) of the task frame this controller steers, at `state`: the matrix each
    /// robot's law pseudo-inverts when its view is `state` itself.
    pub fn jacobian_at(&mut self, state: &State) -> Result<Matrix6xX<f64>, NumericError> {
        let view = (&mut self.view_kin, &mut self.ws, &mut self.j_view);
        jacobian_of(&self.sys, state, &self.cfg.task, view)?;
        Ok(self.j_view.clone())
    }

    /// The desired course.
    pub fn course(&self) -> &DesiredCourse {
        &self.course
    }

    /// The settings.
    pub fn config(&self) -> &ControlConfig {
        &self.cfg
    }

    /// The state shown `d` samples ago (clamped to the first).
    fn shown(&self, d: usize) -> &State {
        let d = d.min(self.steps - 1);
        let cap = self.history.len();
        &self.history[(self.steps - 1 - d) % cap]
    }

    /// One sample: shown the plant's state at sample `k`, computes each robot's command
    /// (Eq. 9, or Eqs. 10-11 with several robots) and writes into `out` the rate to hold over
    /// `[k, k+1)`. Samples are shown in order, one step each.
    pub fn step(
        &mut self,
        k: usize,
        state: &State,
        out: &mut ControlOutput,
    ) -> Result<(), ControlError> {
        let n = self.sys.dof();
        if state.q.len() != n {
            return Err(ControlError::Size {
                got: state.q.len(),
                expected: n,
            });
        }
        let period = self.cfg.period;
        let rows = self.cfg.space.rows();
        let t = k as f64 * period;
        let cap = self.history.len();
        let slot = self.steps % cap;
        self.history[slot].root = state.root;
        self.history[slot].q.copy_from(&state.q);
        self.steps += 1;

        // The one kinematics pass of this state: task pose, null-space term, and the J* of
        // every robot whose view is the state itself.
        forward_kinematics(&self.sys, state, &mut self.kin);
        out.actual = TaskPose::from_kinematics(&self.cfg.task, &self.kin);
        out.desired = self.course.at(t);
        let next = self.course.at(t + period);
        task_error_into(&out.desired, &out.actual, rows, &mut out.error);
        desired_rate_into(&out.desired, &next, period, rows, &mut self.rhs);
        for i in 0..self.rhs.len() {
            self.rhs[i] -= self.cfg.gain[i] * out.error[i];
        }
        let null = self.null_vector();

        out.computed.fill(0.0);
        let mut sigma_min = f64::INFINITY;
        let mut have_now = false;
        let numeric = |source| ControlError::Numeric { time: t, source };
        for r in 0..self.sys.robots.len() {
            // Robot r's view: its own angles now, the others' d_r samples ago (clamped at 0).
            let d = self.cfg.communication_delays[r];
            let j6 = if self.view_is_state(r, d) {
                if !have_now {
                    gjm_into(
                        &self.sys,
                        &self.kin,
                        &self.cfg.task,
                        &mut self.ws,
                        &mut self.j_now,
                    )
                    .map_err(numeric)?;
                    have_now = true;
                }
                &self.j_now
            } else {
                self.set_view(r, d, state);
                let view = (&mut self.view_kin, &mut self.ws, &mut self.j_view);
                jacobian_of(&self.sys, &self.view, &self.cfg.task, view).map_err(numeric)?;
                &self.j_view
            };
            for (i, &row) in rows.iter().enumerate() {
                for c in 0..n {
                    self.jm[(i, c)] = j6[(row, c)];
                }
            }
            let robot = |c: &Self| c.sys.robots[r].name.clone();
            let smin = self
                .pinv
                .factor(&self.jm, self.cfg.damping)
                .map_err(|source| ControlError::Pinv {
                    time: t,
                    robot: robot(self),
                    source,
                })?;
            sigma_min = sigma_min.min(smin);
            if self.cfg.damping == 0.0 && smin < self.cfg.min_singular_value {
                return Err(ControlError::Singular {
                    time: t,
                    robot: robot(self),
                    sigma: smin,
                    limit: self.cfg.min_singular_value,
                });
            }
            self.pinv.apply(&self.rhs, &mut self.qd);
            if null {
                // qd += (I - pinv(J) J) k
                self.jm.mul_to(&self.kn, &mut self.y);
                self.pinv.apply(&self.y, &mut self.tmp);
                for c in 0..n {
                    self.qd[c] += self.kn[c] - self.tmp[c];
                }
            }
            let range = self.sys.robot_range(r);
            out.computed
                .rows_mut(range.start, range.len())
                .copy_from(&self.qd.rows(range.start, range.len()));
        }
        if !out.computed.iter().all(|x| x.is_finite()) {
            return Err(ControlError::Numeric {
                time: t,
                source: NumericError::NotFinite {
                    what: "joint-rate command",
                },
            });
        }
        out.sigma_min = sigma_min;
        // The delay line: computed now, applied d_c samples later, zero before.
        let dc = self.cfg.computation_delay;
        let cap = self.pending.len();
        let step = self.steps - 1;
        self.pending[step % cap].copy_from(&out.computed);
        if step >= dc {
            out.applied.copy_from(&self.pending[(step - dc) % cap]);
        } else {
            out.applied.fill(0.0);
        }
        Ok(())
    }

    /// Whether robot `r`'s view with the others `d` samples old is the current state (no
    /// delay, one robot, or the others did not move): then its J* is the state's own.
    fn view_is_state(&self, r: usize, d: usize) -> bool {
        if d == 0 || self.steps == 1 {
            return true;
        }
        let (now, then) = (self.shown(0), self.shown(d));
        (0..self.sys.robots.len()).filter(|&s| s != r).all(|s| {
            let range = self.sys.robot_range(s);
            now.q.rows(range.start, range.len()) == then.q.rows(range.start, range.len())
        })
    }

    /// Sets `view` to the state at which robot `r` evaluates the mixed-time `J*(k, k - d)`
    /// (Eqs. 10-11): the object's pose and robot `r`'s joint angles from `current`, every
    /// other robot's from `d` samples ago.
    fn set_view(&mut self, r: usize, d: usize, current: &State) {
        self.view.root = current.root;
        self.view.q.copy_from(&current.q);
        let cap = self.history.len();
        let slot = (self.steps - 1 - d.min(self.steps - 1)) % cap;
        for s in (0..self.sys.robots.len()).filter(|&s| s != r) {
            let range = self.sys.robot_range(s);
            self.view
                .q
                .rows_mut(range.start, range.len())
                .copy_from(&self.history[slot].q.rows(range.start, range.len()));
        }
    }

    /// Fills `kn` with the null-space vector `k` of Eq. 8 for the configured secondary
    /// objective, from the kinematics of this sample's state; false when there is none.
    fn null_vector(&mut self) -> bool {
        match self.cfg.null_space {
            NullSpace::None => false,
            NullSpace::BaseAttitude => {
                // Gradient descent on sum_r |log(R_base0 R_base^T)|^2 / 2: within the null space
                // of J* the object does not turn, so the base turns with J_R,base qdot.
                self.kn.fill(0.0);
                for (r, robot) in self.sys.robots.iter().enumerate() {
                    let e = se3::log(
                        &(self.base_start[r] * self.kin.pose[robot.base].rotation.inverse()),
                    ) * self.cfg.null_gain;
                    rotation_jacobian(&self.sys, &self.kin, robot.base, &mut self.jr);
                    self.jr.tr_mul_to(&e, &mut self.tmp);
                    self.kn += &self.tmp;
                }
                true
            }
        }
    }
}

/// `J*` (Eq. 5 / 7) of `task` at `state`, into the last of `(kin, ws, out)`: the kinematics of
/// `state` in `kin`, the GJM's workspace `ws`.
fn jacobian_of(
    sys: &System,
    state: &State,
    task: &InterestPoint,
    (kin, ws, out): (&mut Kinematics, &mut GjmWorkspace, &mut Matrix6xX<f64>),
) -> Result<(), NumericError> {
    forward_kinematics(sys, state, kin);
    gjm_into(sys, kin, task, ws, out)
}
