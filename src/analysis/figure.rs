//! The registry of figures: every number the report, the baselines, the convergence study and
//! the log carry, with its name, unit, meaning, which way is better, and whether it is a
//! headline. Figures are named by [`FigureId`]; their names appear only here.

/// Which way a figure may move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sense {
    /// An error: smaller is better.
    Lower,
    /// A fingerprint of the model or the course: any move is a change.
    Both,
}

/// The definition of one figure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureDef {
    /// Its identity.
    pub id: FigureId,
    /// Its name in the report JSON, the baselines, the tolerances and the tables.
    pub name: &'static str,
    /// Its unit (`1` for ratios).
    pub unit: &'static str,
    /// What it means, in one line.
    pub what: &'static str,
    /// Which way is better.
    pub sense: Sense,
    /// Whether it is one of the few figures a reader looks at first.
    pub headline: bool,
}

macro_rules! figures {
    ($( $id:ident = $name:literal, $unit:literal, $sense:ident, $headline:literal, $what:literal; )*) => {
        /// The identity of a figure.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum FigureId {
            $(
                #[doc = $what]
                $id,
            )*
        }

        /// Every figure, in report order.
        pub static FIGURES: &[FigureDef] = &[
            $( FigureDef {
                id: FigureId::$id,
                name: $name,
                unit: $unit,
                what: $what,
                sense: Sense::$sense,
                headline: $headline,
            }, )*
        ];
    };
}

figures! {
    FinalRotation = "final_rotation", "deg", Both, false,
        "rotation of the task body from its start, at the end";
    FinalAttitudeError = "final_attitude_error", "deg", Lower, true,
        "|e_theta| of the task error at the end";
    FinalPositionError = "final_position_error", "m", Lower, false,
        "|e_p| of the task error at the end";
    MaxAttitudeError = "max_attitude_error", "deg", Lower, false,
        "largest |e_theta| over the run";
    MaxPositionError = "max_position_error", "m", Lower, true,
        "largest |e_p| over the run";
    MaxLinearMomentum = "max_linear_momentum", "kg m/s", Lower, false,
        "largest |P| over the run";
    MaxAngularMomentum = "max_angular_momentum", "kg m^2/s", Lower, false,
        "largest |L| about the system's centre of mass over the run";
    LinearMomentumScale = "linear_momentum_scale", "kg m/s", Both, false,
        "peak of sum m_i |v_i|: the scale of the linear momentum drift";
    AngularMomentumScale = "angular_momentum_scale", "kg m^2/s", Both, false,
        "peak of sum |I_i w_i| + |r_i - r_g| m_i |v_i|: the scale of the angular momentum drift";
    RelativeLinearMomentumDrift = "relative_linear_momentum_drift", "1", Lower, true,
        "largest |P| over its scale";
    RelativeAngularMomentumDrift = "relative_angular_momentum_drift", "1", Lower, true,
        "largest |L| about the system's centre of mass over its scale";
    ComDrift = "com_drift", "m", Lower, false,
        "largest displacement of the system's centre of mass";
    MinSingularValue = "min_singular_value", "1", Both, false,
        "smallest singular value of the J* the controller used (m/rad or rad/rad)";
    MaxJointRate = "max_joint_rate", "rad/s", Both, false,
        "largest applied joint rate";
    GjmPredictionErrorMedian = "gjm_prediction_error_median", "1", Lower, true,
        "|twist - J* qdot| / max(|twist|, floor) at the end of each sample, median";
    GjmPredictionErrorP95 = "gjm_prediction_error_p95", "1", Lower, false,
        "95th percentile of the GJM prediction error";
    GjmPredictionErrorMax = "gjm_prediction_error_max", "1", Lower, true,
        "largest GJM prediction error";
    GjmPredictionFloor = "gjm_prediction_floor", "m/s, rad/s", Both, false,
        "floor of the GJM prediction error's denominator: 1% of the run's peak object twist";
    GjmPredictionErrorMedianStartOfSample = "gjm_prediction_error_median_start_of_sample", "1", Lower, false,
        "the GJM prediction error's median with J* at the start-of-sample configuration";
    ProbedJacobianErrorMax = "probed_jacobian_error_max", "1", Lower, true,
        "unit rate on each joint alone for one sample from rest: |twist - J* qdot| / |J* qdot|, largest";
    ModelJacobianErrorMax = "model_jacobian_error_max", "1", Lower, false,
        "J* from the engine's own mass matrix (-M_rr^-1 M_rj, in the task frame) against the GJM's, largest entry of the difference over the GJM's largest, worst sample: the engine's model alone, no integration in it (n/a for a plant without a mass matrix)";
    FinalDivergencePosition = "final_divergence_position", "m", Lower, true,
        "distance of the object's centre of mass from the reference run's, at the end";
    FinalDivergenceAttitude = "final_divergence_attitude", "deg", Lower, true,
        "angle between the object's attitude and the reference run's, at the end";
    MaxDivergencePosition = "max_divergence_position", "m", Lower, false,
        "largest distance of the object's centre of mass from the reference run's";
    MaxDivergenceAttitude = "max_divergence_attitude", "deg", Lower, false,
        "largest angle between the object's attitude and the reference run's";
    FinalDivergencePositionFeedback = "final_divergence_position_feedback", "m", Lower, false,
        "part of the final position divergence from the plant's controller commanding other rates than the reference's: the reference plant driven by this plant's commands against the reference run (zero in a replay)";
    FinalDivergenceAttitudeFeedback = "final_divergence_attitude_feedback", "deg", Lower, false,
        "the same part of the final attitude divergence";
    FinalDivergencePositionDrive = "final_divergence_position_drive", "m", Lower, true,
        "part of the final position divergence from the joints not following their command: the reference plant driven by this plant's own joint motion against it driven by the commands";
    FinalDivergenceAttitudeDrive = "final_divergence_attitude_drive", "deg", Lower, false,
        "the same part of the final attitude divergence";
    FinalDivergencePositionIntegrator = "final_divergence_position_integrator", "m", Lower, true,
        "part of the final position divergence the engine's integration of the object's motion adds: the plant against the reference plant driven by this plant's own joint motion";
    FinalDivergenceAttitudeIntegrator = "final_divergence_attitude_integrator", "deg", Lower, false,
        "the same part of the final attitude divergence";
    MaxJointAngleError = "max_joint_angle_error", "rad", Lower, false,
        "largest |joint coordinate - the integral of the commanded rates| over the run (m for prismatic joints)";
    MotorTrackingMedian = "motor_tracking_median", "rad/s", Lower, false,
        "largest |actual - applied joint rate| at the end of each sample, median";
    MotorTrackingMax = "motor_tracking_max", "rad/s", Lower, false,
        "largest |actual - applied joint rate| over the run";
    MaxJointSlip = "max_joint_slip", "m", Lower, false,
        "largest distance between the two halves of a joint anchor";
    JointLimitExcursionMax = "joint_limit_excursion_max", "rad", Lower, false,
        "largest excursion of a joint coordinate past its position limit (URDF limit lower, upper) at any sample, 0 within (m for prismatic joints); the report names the joint (n/a without limits)";
    JointRateLimitExcursionMax = "joint_rate_limit_excursion_max", "rad/s", Lower, false,
        "largest excursion of a joint's actual rate past its rate limit (URDF limit velocity) at the end of any sample, 0 within (m/s for prismatic joints); the report names the joint (n/a without limits)";
}

impl FigureId {
    /// The definition.
    pub fn def(self) -> &'static FigureDef {
        // FIGURES lists the ids in declaration order.
        &FIGURES[self as usize]
    }

    /// The name.
    pub fn name(self) -> &'static str {
        self.def().name
    }

    /// The unit.
    pub fn unit(self) -> &'static str {
        self.def().unit
    }

    /// The figure called `name`.
    pub fn from_name(name: &str) -> Option<FigureId> {
        FIGURES.iter().find(|f| f.name == name).map(|f| f.id)
    }
}

/// The values of a plant's figures, in registry order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Figures(pub Vec<(FigureId, f64)>);

impl Figures {
    /// Sets a figure.
    pub fn set(&mut self, id: FigureId, value: f64) {
        match self.0.iter_mut().find(|(i, _)| *i == id) {
            Some(slot) => slot.1 = value,
            None => {
                self.0.push((id, value));
                self.0.sort_by_key(|(i, _)| *i);
            }
        }
    }

    /// The value of a figure.
    pub fn get(&self, id: FigureId) -> Option<f64> {
        self.0.iter().find(|(i, _)| *i == id).map(|(_, v)| *v)
    }

    /// The value of a figure the analysis always computes.
    pub fn value(&self, id: FigureId) -> f64 {
        self.get(id).unwrap_or(f64::NAN)
    }

    /// The figures with their definitions.
    pub fn iter(&self) -> impl Iterator<Item = (&'static FigureDef, f64)> + '_ {
        self.0.iter().map(|(i, v)| (i.def(), *v))
    }
}
