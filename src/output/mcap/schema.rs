//! The log's own message schemas, each declared once. The `message!` declaration of a
//! message gives the struct the writer fills (protobuf by `foxglove::Encode`, field numbers in
//! declaration order), its decoder (the same field numbers, by position) and its CSV columns,
//! so the writer, the reader and the CSV export cannot disagree.

use prost::bytes::Buf;
use prost::encoding::{
    decode_key, decode_varint, double, skip_field, string, DecodeContext, WireType,
};

/// Schema name of [`PlantState`] messages (`/<source>/state`).
pub const STATE_SCHEMA: &str = "plantstate.PlantState";
/// Schema name of [`CompareMetrics`] messages (`/compare/metrics`).
pub const METRICS_SCHEMA: &str = "comparemetrics.CompareMetrics";
/// Topic of the per-sample comparison.
pub const METRICS_TOPIC: &str = "/compare/metrics";
/// Topic of the comparison's plot points: [`CompareMetrics`] at every [`PLOT_STRIDE`]-th
/// sample (see [`PLOT_STRIDE`] for why).
pub const METRICS_PLOT_TOPIC: &str = "/compare/metrics/plot";

/// The plot topics (`/<source>/state/plot`, [`METRICS_PLOT_TOPIC`]) carry every
/// `PLOT_STRIDE`-th sample of their full-rate channel (4 Hz at the shipped 100 Hz), each at
/// its own phase within the stride (source `i` of `n` at samples `k` with
/// `k % PLOT_STRIDE == i * PLOT_STRIDE / n`; the comparison at the first engine's phase).
/// Foxglove 1.48 draws each plotted message as a dot 30% darker than its series and ignores
/// `lineSize`: at 100 Hz the dots merge into a dark line, at 4 Hz the line between them shows
/// in the legend's colour, and the phases keep a series that coincides with another (the
/// reference, under the engines) visible as its own dots.
pub const PLOT_STRIDE: usize = 25;

/// Why a payload could not be decoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecodeError {
    /// Not a valid protobuf message of this shape.
    #[error(transparent)]
    Wire(#[from] prost::DecodeError),
    /// A nested message claims more bytes than its buffer holds.
    #[error("a nested message of {needed} bytes has only {left} left")]
    Truncated {
        /// Bytes the message claims.
        needed: u64,
        /// Bytes left.
        left: usize,
    },
    /// A fixed-size field has the wrong number of values.
    #[error("field '{field}' has {found} values, expected {expected}")]
    Size {
        /// The field.
        field: &'static str,
        /// Values expected.
        expected: usize,
        /// Values found.
        found: usize,
    },
}

/// How a field becomes CSV columns.
#[derive(Debug, Clone, Copy)]
pub enum Columns {
    /// One column of this name.
    One(&'static str),
    /// One column per value, with these names.
    Named(&'static [&'static str]),
    /// One column per value, named by this prefix and the index (`q0`, `q1`, ...).
    Indexed(&'static str),
    /// Nested messages: their columns, prefixed by the field name and the index.
    Nested(&'static str),
}

/// A field type the schema can carry: how it is read off the wire and written to CSV.
pub trait Field: Sized {
    /// What the wire gives before checks (a fixed-size array arrives as a vector).
    type Wire: Default;
    /// Merges one occurrence of the field from `buf`.
    fn merge(
        wire: &mut Self::Wire,
        wt: WireType,
        buf: &mut &[u8],
        ctx: DecodeContext,
    ) -> Result<(), DecodeError>;
    /// The value from what the wire gave.
    fn finish(wire: Self::Wire, field: &'static str) -> Result<Self, DecodeError>;
    /// CSV column names of this value.
    fn header(&self, cols: Columns, out: &mut Vec<String>);
    /// The CSV cells of this value, as text (quoting is the writer's, `output::csv`).
    fn cells(&self, out: &mut Vec<String>);
}

/// A field of one scalar value: read whole off the wire by prost's `$codec`, one CSV column,
/// its cell `$cell` of the value.
macro_rules! scalar_field {
    ($ty:ty, $codec:ident, |$v:ident| $cell:expr) => {
        impl Field for $ty {
            type Wire = $ty;
            fn merge(
                wire: &mut $ty,
                wt: WireType,
                buf: &mut &[u8],
                ctx: DecodeContext,
            ) -> Result<(), DecodeError> {
                Ok($codec::merge(wt, wire, buf, ctx)?)
            }
            fn finish(wire: $ty, _: &'static str) -> Result<Self, DecodeError> {
                Ok(wire)
            }
            fn header(&self, cols: Columns, out: &mut Vec<String>) {
                if let Columns::One(name) = cols {
                    out.push(name.to_string());
                }
            }
            fn cells(&self, out: &mut Vec<String>) {
                let $v = self;
                out.push($cell);
            }
        }
    };
}

// A number with full precision (`{:?}` reads back to the same bits); text as it is.
scalar_field!(f64, double, |x| format!("{x:?}"));
scalar_field!(String, string, |text| text.clone());

fn value_columns(n: usize, cols: Columns, out: &mut Vec<String>) {
    match cols {
        Columns::Named(names) => out.extend(names.iter().map(|s| s.to_string())),
        Columns::Indexed(prefix) => out.extend((0..n).map(|i| format!("{prefix}{i}"))),
        Columns::One(name) | Columns::Nested(name) => {
            out.extend((0..n).map(|i| format!("{name}{i}")))
        }
    }
}

impl Field for Vec<f64> {
    type Wire = Vec<f64>;
    fn merge(
        wire: &mut Vec<f64>,
        wt: WireType,
        buf: &mut &[u8],
        ctx: DecodeContext,
    ) -> Result<(), DecodeError> {
        Ok(double::merge_repeated(wt, wire, buf, ctx)?)
    }
    fn finish(wire: Vec<f64>, _: &'static str) -> Result<Self, DecodeError> {
        Ok(wire)
    }
    fn header(&self, cols: Columns, out: &mut Vec<String>) {
        value_columns(self.len(), cols, out);
    }
    fn cells(&self, out: &mut Vec<String>) {
        self.iter().for_each(|x| x.cells(out));
    }
}

/// A fixed number of values: read as a [`Vec<f64>`] is, then checked for its length.
impl<const N: usize> Field for [f64; N] {
    type Wire = Vec<f64>;
    fn merge(
        wire: &mut Vec<f64>,
        wt: WireType,
        buf: &mut &[u8],
        ctx: DecodeContext,
    ) -> Result<(), DecodeError> {
        <Vec<f64> as Field>::merge(wire, wt, buf, ctx)
    }
    fn finish(wire: Vec<f64>, field: &'static str) -> Result<Self, DecodeError> {
        let found = wire.len();
        wire.try_into().map_err(|_| DecodeError::Size {
            field,
            expected: N,
            found,
        })
    }
    fn header(&self, cols: Columns, out: &mut Vec<String>) {
        value_columns(N, cols, out);
    }
    fn cells(&self, out: &mut Vec<String>) {
        self.iter().for_each(|x| x.cells(out));
    }
}

/// A message of this module: decodable and writable as CSV.
pub trait Message: Sized + Default {
    /// Decodes a payload written by the `foxglove::Encode` derive of the same struct.
    fn decode(buf: &[u8]) -> Result<Self, DecodeError>;
    /// CSV column names.
    fn csv_header(&self) -> Vec<String>;
    /// The cells of one CSV row.
    fn csv_row(&self) -> Vec<String>;
}

impl<M: Message> Field for Vec<M> {
    type Wire = Vec<M>;
    fn merge(
        wire: &mut Vec<M>,
        wt: WireType,
        buf: &mut &[u8],
        _ctx: DecodeContext,
    ) -> Result<(), DecodeError> {
        prost::encoding::check_wire_type(WireType::LengthDelimited, wt)?;
        let len = decode_varint(buf)?;
        if len > buf.remaining() as u64 {
            return Err(DecodeError::Truncated {
                needed: len,
                left: buf.remaining(),
            });
        }
        let (head, tail) = buf.split_at(len as usize);
        wire.push(M::decode(head)?);
        *buf = tail;
        Ok(())
    }
    fn finish(wire: Vec<M>, _: &'static str) -> Result<Self, DecodeError> {
        Ok(wire)
    }
    fn header(&self, cols: Columns, out: &mut Vec<String>) {
        let prefix = match cols {
            Columns::Nested(p) | Columns::One(p) | Columns::Indexed(p) => p,
            Columns::Named(_) => "",
        };
        for (i, m) in self.iter().enumerate() {
            out.extend(
                m.csv_header()
                    .into_iter()
                    .map(|h| format!("{prefix}[{i}].{h}")),
            );
        }
    }
    fn cells(&self, out: &mut Vec<String>) {
        for m in self {
            out.extend(m.csv_row());
        }
    }
}

/// Declares a message once: the struct (with `foxglove::Encode`, which numbers the fields 1,
/// 2, ... in declaration order), its [`Message`] decoder (which reads them by the same
/// numbers) and its CSV columns.
macro_rules! message {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$fmeta:meta])* $field:ident : $ty:ty => $cols:expr, )*
        }
    ) => {
        $(#[$meta])*
        #[derive(foxglove::Encode, Debug, Clone, Default, PartialEq)]
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $ty, )*
        }

        impl Message for $name {
            fn decode(mut buf: &[u8]) -> Result<Self, DecodeError> {
                #[derive(Default)]
                #[allow(non_snake_case)]
                struct Wire { $( $field: <$ty as Field>::Wire, )* }
                let mut w = Wire::default();
                let ctx = DecodeContext::default();
                while buf.has_remaining() {
                    let (tag, wt) = decode_key(&mut buf)?;
                    let mut number = 0u32;
                    let mut known = false;
                    $(
                        number += 1;
                        if !known && tag == number {
                            <$ty as Field>::merge(&mut w.$field, wt, &mut buf, ctx.clone())?;
                            known = true;
                        }
                    )*
                    let _ = number;
                    if !known {
                        skip_field(wt, tag, &mut buf, ctx.clone())?;
                    }
                }
                Ok(Self {
                    $( $field: <$ty as Field>::finish(w.$field, stringify!($field))?, )*
                })
            }

            fn csv_header(&self) -> Vec<String> {
                let mut out = Vec::new();
                $( Field::header(&self.$field, $cols, &mut out); )*
                out
            }

            fn csv_row(&self) -> Vec<String> {
                let mut out = Vec::new();
                $( Field::cells(&self.$field, &mut out); )*
                out
            }
        }
    };
}

message! {
    /// One plant's state at a sample, on `/<source>/state` (schema [`STATE_SCHEMA`]).
    pub struct PlantState {
        /// Simulation time \[s\].
        t: f64 => Columns::One("t"),
        /// Position of the object's frame origin \[m\], world frame.
        object_position: [f64; 3] => Columns::Named(&["x", "y", "z"]),
        /// Attitude of the object, quaternion `(x, y, z, w)`.
        object_orientation: [f64; 4] => Columns::Named(&["qx", "qy", "qz", "qw"]),
        /// Joint coordinates \[rad or m\].
        joint_angles: Vec<f64> => Columns::Indexed("q"),
        /// Joint rates the controller computed at this sample \[rad/s or m/s\].
        commanded_rates: Vec<f64> => Columns::Indexed("commanded"),
        /// Joint rates held over `[k, k+1)` \[rad/s or m/s\].
        applied_rates: Vec<f64> => Columns::Indexed("applied"),
        /// Joint rates the plant actually had at the end of the interval (zeros at the last
        /// sample).
        joint_rates: Vec<f64> => Columns::Indexed("rate"),
        /// Object twist `(v, w)` at the end of the interval: centre-of-mass velocity \[m/s\] and
        /// angular velocity \[rad/s\], world frame (zeros at the last sample).
        object_twist: [f64; 6] => Columns::Named(&["vx", "vy", "vz", "wx", "wy", "wz"]),
        /// Total linear momentum P \[kg m/s\] at the end of the interval (zeros at the last
        /// sample).
        linear_momentum: [f64; 3] => Columns::Named(&["px", "py", "pz"]),
        /// Total angular momentum L about the world origin \[kg m^2/s\] (zeros at the last
        /// sample).
        angular_momentum: [f64; 3] => Columns::Named(&["lx", "ly", "lz"]),
        /// Task error `e(k)` in the task's rows (\[m\], \[rad\]); planar: `(x, y, theta)`.
        tracking_error: Vec<f64> => Columns::Indexed("e"),
        /// Smallest singular value of the J* the controller used.
        sigma_min: f64 => Columns::One("sigma_min"),
        /// The last task row of `tracking_error` in degrees (the attitude error about z of
        /// the shipped tasks, theta for planar ones): the scalar the viewer plots, so that no
        /// layout needs a negative index (Lichtblick reads none).
        attitude_error_deg: f64 => Columns::One("attitude_error_deg"),
    }
}

message! {
    /// One engine plant against the reference at a sample (nested in [`CompareMetrics`]).
    /// Every value is the one the report's figures are reduced from
    /// (`analysis::plant::Series`). The fields that need the end-of-interval readings
    /// (`gjm_error`, `gjm_relative_error`, `motor_tracking`, the momenta, their scales and
    /// drifts) are NaN at the last sample, which has none: the channel's metadata says so
    /// (key `nan`), for a reader that sees only the log.
    pub struct SourceMetrics {
        /// The source (plant) name.
        source: String => Columns::One("source"),
        /// GJM prediction error `|twist - J* qdot|` \[SI, m/s and rad/s combined\].
        gjm_error: f64 => Columns::One("gjm_error"),
        /// GJM prediction error relative to `max(|twist|, floor)`, the floor 1% of the run's
        /// peak twist: the series of the report's `gjm_prediction_error_*`.
        gjm_relative_error: f64 => Columns::One("gjm_relative_error"),
        /// Distance of the object's centre of mass from the reference's \[m\].
        position_divergence: f64 => Columns::One("position_divergence"),
        /// Attitude of the object against the reference's \[deg\].
        attitude_divergence_deg: f64 => Columns::One("attitude_divergence_deg"),
        /// |P| \[kg m/s\].
        linear_momentum: f64 => Columns::One("linear_momentum"),
        /// |L| about the system's centre of mass \[kg m^2/s\].
        angular_momentum: f64 => Columns::One("angular_momentum"),
        /// Largest |actual - applied| joint rate \[rad/s or m/s\].
        motor_tracking: f64 => Columns::One("motor_tracking"),
        /// The motion's linear momentum scale `sum m_i |v_i|` \[kg m/s\]; the report's
        /// relative drift is max |P| / max of this.
        linear_momentum_scale: f64 => Columns::One("linear_momentum_scale"),
        /// The motion's angular momentum scale \[kg m^2/s\]; the report's relative drift is
        /// max |L| / max of this.
        angular_momentum_scale: f64 => Columns::One("angular_momentum_scale"),
        /// |P| over the largest `linear_momentum_scale` of the run \[1\]: its peak over the run
        /// is the report's relative linear momentum drift.
        linear_momentum_drift: f64 => Columns::One("linear_momentum_drift"),
        /// |L| over the largest `angular_momentum_scale` of the run \[1\]: its peak over the
        /// run is the report's relative angular momentum drift.
        angular_momentum_drift: f64 => Columns::One("angular_momentum_drift"),
    }
}

message! {
    /// The per-sample comparison on `/compare/metrics` (schema [`METRICS_SCHEMA`]).
    pub struct CompareMetrics {
        /// Simulation time \[s\].
        t: f64 => Columns::One("t"),
        /// The reference source.
        reference: String => Columns::One("reference"),
        /// One entry per engine source, in source order.
        sources: Vec<SourceMetrics> => Columns::Nested("sources"),
    }
}
