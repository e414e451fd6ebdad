//! The task's desired course and the discrete Resolved Motion Rate Control law (Eqs. 8-11),
//! with the computation delay and each robot's communication delay.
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

use crate::error::NumericError;
use crate::gjm::{gjm, mixed_state, GjmWorkspace, InterestPoint, PLANAR_ROWS};
use crate::kinematics::rotation_jacobian;
use crate::model::System;
use crate::scenario::{NullSpace, Scenario};
use crate::se3;
use crate::state::State;
use nalgebra::{DMatrix, DVector, Matrix3xX, UnitQuaternion, Vector3};
use std::collections::VecDeque;

/// The quintic rest-to-rest profile `s(t) = 10 u^3 - 15 u^4 + 6 u^5`, `u = t / duration`
/// clamped to \[0, 1\]: zero rate and acceleration at both ends.
pub fn quintic(t: f64, duration: f64) -> f64 {
    let u = (t / duration).clamp(0.0, 1.0);
    u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
}

/// A pose of the task frame: the interest point's position and the task body's attitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskPose {
    /// Interest point \[m\], world frame.
    pub position: Vector3<f64>,
    /// Attitude of the task body.
    pub attitude: UnitQuaternion<f64>,
}

impl TaskPose {
    /// The task pose of `state`.
    pub fn of(sys: &System, task: &InterestPoint, state: &State, ws: &mut GjmWorkspace) -> Self {
        crate::kinematics::forward_kinematics(sys, state, &mut ws.kin);
        Self {
            position: task.world(&ws.kin),
            attitude: ws.kin.pose[task.body].rotation,
        }
    }

    /// The attitude about z \[rad\] (the planar task's theta; exact for planar motion).
    pub fn yaw(&self) -> f64 {
        let (_, _, yaw) = self.attitude.euler_angles();
        yaw
    }
}

/// The desired course: from the initial task pose, a quintic in translation and in rotation
/// about a fixed world axis, then a hold.
#[derive(Debug, Clone)]
pub struct DesiredCourse {
    /// Task pose at t = 0.
    pub start: TaskPose,
    /// Total displacement of the interest point \[m\].
    pub translation: Vector3<f64>,
    /// Total rotation as a rotation vector (axis times angle) \[rad\].
    pub rotation: Vector3<f64>,
    /// Duration of the quintic \[s\].
    pub duration: f64,
}

impl DesiredCourse {
    /// The desired task pose at time `t` \[s\].
    pub fn at(&self, t: f64) -> TaskPose {
        let s = quintic(t, self.duration);
        TaskPose {
            position: self.start.position + self.translation * s,
            attitude: se3::exp(&(self.rotation * s)) * self.start.attitude,
        }
    }
}

/// The task error `x_d - x` in the task's rows: position difference and the rotation vector of
/// `R_d R^T` (whose z entry is `theta_d - theta` for planar motion).
pub fn task_error(desired: &TaskPose, actual: &TaskPose, rows: &[usize]) -> DVector<f64> {
    let dp = desired.position - actual.position;
    let dr = se3::log(&(desired.attitude * actual.attitude.inverse()));
    let full = [dp.x, dp.y, dp.z, dr.x, dr.y, dr.z];
    DVector::from_iterator(rows.len(), rows.iter().map(|&r| full[r]))
}

/// The desired task velocity `nu_d(k+1) = (x_d(k+1) - x_d(k)) / T` in the task's rows.
pub fn desired_rate(now: &TaskPose, next: &TaskPose, period: f64, rows: &[usize]) -> DVector<f64> {
    let mut v = task_error(next, now, rows);
    v /= period;
    v
}

/// The (damped) pseudo-inverse of `j` from its SVD, and its smallest singular value.
/// With `damping = mu > 0` each singular value `s` is inverted as `s / (s^2 + mu^2)` (damped
/// least squares); with `mu = 0` as `1 / s`, values below a relative 1e-12 counted as zero.
pub fn pseudo_inverse(j: &DMatrix<f64>, damping: f64) -> (DMatrix<f64>, f64) {
    let svd = j.clone().svd(true, true);
    let (u, vt) = match (&svd.u, &svd.v_t) {
        (Some(u), Some(vt)) => (u, vt),
        _ => unreachable!("svd called with u and v_t requested"),
    };
    let smax = svd.singular_values.max();
    let smin = if j.nrows() <= j.ncols() {
        svd.singular_values.min()
    } else {
        0.0
    };
    let inv = svd.singular_values.map(|s| {
        if damping > 0.0 {
            s / (s * s + damping * damping)
        } else if s > 1e-12 * smax {
            1.0 / s
        } else {
            0.0
        }
    });
    let pinv = vt.transpose() * DMatrix::from_diagonal(&inv) * u.transpose();
    (pinv, smin)
}

/// What the controller decided at one sample.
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
    /// The smallest singular value of the `J*` each robot used, the lowest of them [m or rad
    /// per rad].
    pub sigma_min: f64,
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
}

/// The RMRC controller of one plant: a copy of the law per robot, the delay lines, and the
/// desired course. It knows nothing of the plant it drives beyond the states it is shown.
#[derive(Debug, Clone)]
pub struct Controller {
    sys: System,
    task: InterestPoint,
    rows: Vec<usize>,
    lambda: DVector<f64>,
    period: f64,
    computation_delay: usize,
    communication_delays: Vec<usize>,
    null_space: NullSpace,
    null_gain: f64,
    damping: f64,
    min_singular_value: f64,
    course: DesiredCourse,
    base_start: Vec<UnitQuaternion<f64>>,
    history: VecDeque<State>,
    pending: VecDeque<DVector<f64>>,
    ws: GjmWorkspace,
    jr: Matrix3xX<f64>,
}

impl Controller {
    /// The controller for `sc`, with the desired course starting at `initial`'s task pose.
    pub fn new(sc: &Scenario, initial: &State) -> Self {
        let sys = sc.system.clone();
        let task = task_of(sc);
        let rows: Vec<usize> = if sc.task.planar {
            PLANAR_ROWS.to_vec()
        } else {
            (0..6).collect()
        };
        let g = &sc.controller.gain;
        let lambda = DVector::from_fn(rows.len(), |i, _| if g.len() == 1 { g[0] } else { g[i] });
        let mut ws = GjmWorkspace::new(&sys);
        let start = TaskPose::of(&sys, &task, initial, &mut ws);
        let axis = Vector3::from(sc.task.axis).normalize();
        let course = DesiredCourse {
            start,
            translation: Vector3::from(sc.task.translation),
            rotation: axis * sc.task.rotation_deg.to_radians(),
            duration: sc.task.duration,
        };
        let base_start = sys
            .robots
            .iter()
            .map(|r| ws.kin.pose[r.base].rotation)
            .collect();
        let jr = Matrix3xX::zeros(sys.dof());
        Self {
            task,
            rows,
            lambda,
            period: sc.controller.period,
            computation_delay: sc.controller.computation_delay,
            communication_delays: sc.communication_delays.clone(),
            null_space: sc.controller.null_space,
            null_gain: sc.controller.null_gain,
            damping: sc.controller.damping,
            min_singular_value: sc.controller.min_singular_value,
            course,
            base_start,
            history: VecDeque::new(),
            pending: VecDeque::new(),
            ws,
            jr,
            sys,
        }
    }

    /// The desired course.
    pub fn course(&self) -> &DesiredCourse {
        &self.course
    }

    /// The task rows (indices into the 6-row twist).
    pub fn rows(&self) -> &[usize] {
        &self.rows
    }

    /// One sample: shown the plant's state at sample `k`, computes each robot's command
    /// (Eq. 9, or Eqs. 10-11 with several robots) and returns the rate to hold over `[k, k+1)`.
    pub fn step(&mut self, k: usize, state: &State) -> Result<ControlOutput, ControlError> {
        let t = k as f64 * self.period;
        let max_delay = self.communication_delays.iter().copied().max().unwrap_or(0);
        self.history.push_front(state.clone());
        self.history.truncate(max_delay + 1);

        let actual = TaskPose::of(&self.sys, &self.task, state, &mut self.ws);
        let desired = self.course.at(t);
        let next = self.course.at(t + self.period);
        let error = task_error(&desired, &actual, &self.rows);
        let mut rhs = desired_rate(&desired, &next, self.period, &self.rows);
        for i in 0..rhs.len() {
            rhs[i] -= self.lambda[i] * error[i];
        }
        let k_null = self.null_vector(state);

        let n = self.sys.dof();
        let mut computed = DVector::zeros(n);
        let mut sigma_min = f64::INFINITY;
        for r in 0..self.sys.robots.len() {
            // Robot r's view: its own angles now, the others' d_r samples ago (clamped at 0).
            let d = self.communication_delays[r].min(self.history.len() - 1);
            let delayed = &self.history[d];
            let views: Vec<&State> = (0..self.sys.robots.len())
                .map(|s| if s == r { state } else { delayed })
                .collect();
            let view = mixed_state(&self.sys, state, &views);
            let j6 = gjm(&self.sys, &view, &self.task, &mut self.ws)
                .map_err(|source| ControlError::Numeric { time: t, source })?;
            let j = crate::gjm::select_rows(&j6, &self.rows);
            let (pinv, smin) = pseudo_inverse(&j, self.damping);
            sigma_min = sigma_min.min(smin);
            if self.damping == 0.0 && smin < self.min_singular_value {
                return Err(ControlError::Singular {
                    time: t,
                    robot: self.sys.robots[r].name.clone(),
                    sigma: smin,
                    limit: self.min_singular_value,
                });
            }
            let mut qd = &pinv * &rhs;
            if let Some(kn) = &k_null {
                qd += kn - &pinv * (&j * kn);
            }
            let range = self.sys.robot_range(r);
            computed
                .rows_mut(range.start, range.len())
                .copy_from(&qd.rows(range.start, range.len()));
        }
        if !computed.iter().all(|x| x.is_finite()) {
            return Err(ControlError::Numeric {
                time: t,
                source: NumericError::NotFinite {
                    what: "joint-rate command",
                    time: t,
                },
            });
        }
        self.pending.push_back(computed.clone());
        let applied = if self.pending.len() > self.computation_delay {
            self.pending
                .pop_front()
                .unwrap_or_else(|| DVector::zeros(n))
        } else {
            DVector::zeros(n)
        };
        Ok(ControlOutput {
            applied,
            computed,
            error,
            desired,
            actual,
            sigma_min,
        })
    }

    /// The null-space vector `k` of Eq. 8 for the configured secondary objective.
    fn null_vector(&mut self, state: &State) -> Option<DVector<f64>> {
        match self.null_space {
            NullSpace::None => None,
            NullSpace::BaseAttitude => {
                // Gradient descent on sum_r |log(R_base0 R_base^T)|^2 / 2: within the null space
                // of J* the object does not turn, so the base turns with J_R,base qdot.
                crate::kinematics::forward_kinematics(&self.sys, state, &mut self.ws.kin);
                let mut k = DVector::zeros(self.sys.dof());
                for (r, robot) in self.sys.robots.iter().enumerate() {
                    let e = se3::log(
                        &(self.base_start[r] * self.ws.kin.pose[robot.base].rotation.inverse()),
                    );
                    rotation_jacobian(&self.sys, &self.ws.kin, robot.base, &mut self.jr);
                    k += self.jr.transpose() * e * self.null_gain;
                }
                Some(k)
            }
        }
    }
}

/// The interest point a scenario's task names (default: the object's centre of mass).
pub fn task_of(sc: &Scenario) -> InterestPoint {
    let sys = &sc.system;
    let body = sc
        .task
        .body
        .as_ref()
        .and_then(|b| sys.body_index(b))
        .unwrap_or(0);
    let point = sc
        .task
        .point
        .map(Vector3::from)
        .unwrap_or(sys.bodies[body].com);
    InterestPoint { body, point }
}
