//! The spec as written: serde's typed view of a spec file ([`SpecFile`] and the tables
//! and axes in it), before the checks of `check.rs` and `spec.rs` give it meaning.
//!
//! Every type here deserializes from the JSON value of the file (TOML is converted
//! first) and refuses a value of the wrong kind with the spec's own one-line wording,
//! "expected a list of numbers (e.g. [10.0]), got the string \"3\""; [`typed`] runs
//! the deserialization through `serde_path_to_error`, so that the message names the
//! key where serde stopped (`sweep.v0.log[2]`). Unknown keys are collected, not
//! refused, so that the checks can word them (and suggest the nearest key).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::marker::PhantomData;

use serde::de::{
    self, value::MapAccessDeserializer, DeserializeOwned, IgnoredAny, MapAccess, SeqAccess, Visitor,
};
use serde::{Deserialize, Deserializer};
use serde_json::{Map, Value};
use serde_path_to_error::Segment;

use super::spec_error::{SpecError, MAX_AXIS_VALUES};

/// The top level of a spec file.
#[derive(Debug, Deserialize)]
pub(crate) struct SpecFile {
    /// `name`.
    #[serde(default, deserialize_with = "given")]
    pub name: Option<Text>,
    /// `description`.
    #[serde(default, deserialize_with = "given")]
    pub description: Option<Text>,
    /// `[model]`: parameter values, checked against `Params` by the spec.
    #[serde(default, deserialize_with = "given")]
    pub model: Option<Table<Map<String, Value>>>,
    /// `[sweep]`.
    #[serde(default, deserialize_with = "given")]
    pub sweep: Option<Table<SweepFile>>,
    /// `[output]`.
    #[serde(default, deserialize_with = "given")]
    pub output: Option<Table<OutputFile>>,
    /// Any other top-level key (refused by the checks).
    #[serde(flatten)]
    pub unknown: BTreeMap<String, IgnoredAny>,
}

/// The `[sweep]` table.
#[derive(Debug, Deserialize)]
pub(crate) struct SweepFile {
    /// `radius`, cm.
    #[serde(default, deserialize_with = "given")]
    pub radius: Option<Numbers>,
    /// `v0`, cm/s.
    #[serde(default, deserialize_with = "given")]
    pub v0: Option<Axis>,
    /// `vn`, cm/s.
    #[serde(default, deserialize_with = "given")]
    pub vn: Option<Axis>,
    /// `theta`, degrees.
    #[serde(default, deserialize_with = "given")]
    pub theta: Option<Numbers>,
    /// `seeds`.
    #[serde(default, deserialize_with = "given")]
    pub seeds: Option<Seeds>,
    /// Every other key: a swept model parameter (typed by the parameter, so kept as
    /// JSON until the checks know which).
    #[serde(flatten)]
    pub model: BTreeMap<String, Value>,
}

/// The `[output]` table.
#[derive(Debug, Deserialize)]
pub(crate) struct OutputFile {
    /// `series_every`: steps between time-series samples.
    #[serde(default, deserialize_with = "given")]
    pub series_every: Option<Count<{ u32::MAX as u64 }>>,
    /// Any other key (refused by the checks).
    #[serde(flatten)]
    pub unknown: BTreeMap<String, IgnoredAny>,
}

/// A numeric sweep axis as written: a list, or a table (a range or a log range).
#[derive(Debug)]
pub(crate) enum Axis {
    /// `[a, b, ...]`.
    List(Vec<f64>),
    /// `{from, to, step}` or `{log = [a, b, n]}`.
    Table(AxisTable),
}

/// The table form of a numeric axis, its keys as written; which form it is, and
/// whether it is complete, the checks decide.
#[derive(Debug, Deserialize)]
pub(crate) struct AxisTable {
    /// `from`: the first value.
    #[serde(default, deserialize_with = "given")]
    pub from: Option<Number>,
    /// `to`: the last value (inclusive).
    #[serde(default, deserialize_with = "given")]
    pub to: Option<Number>,
    /// `step`: the spacing.
    #[serde(default, deserialize_with = "given")]
    pub step: Option<Number>,
    /// `log = [first, last, count]`.
    #[serde(default, deserialize_with = "given")]
    pub log: Option<Log>,
    /// Any other key.
    #[serde(flatten)]
    pub unknown: BTreeMap<String, IgnoredAny>,
}

/// `[first, last, count]` of a log range.
#[derive(Debug)]
pub(crate) struct Log {
    /// The first value.
    pub first: f64,
    /// The last value.
    pub last: f64,
    /// How many values, log-spaced.
    pub count: u64,
}

/// The `seeds` axis as written.
#[derive(Debug)]
pub(crate) enum Seeds {
    /// `n`: seeds 1..=n.
    Count(u64),
    /// `[s, ...]`.
    List(Vec<u64>),
}

/// A string.
#[derive(Debug)]
pub(crate) struct Text(pub String);

/// A finite number (integer or float).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Number(pub f64);

/// A list of numbers.
#[derive(Debug)]
pub(crate) struct Numbers(pub Vec<f64>);

/// An integer in 1..=MAX.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Count<const MAX: u64>(pub u64);

/// A non-negative integer, one seed of a list.
#[derive(Debug, Clone, Copy)]
struct Seed(u64);

/// A table holding `T`; any other value is refused naming its kind.
#[derive(Debug)]
pub(crate) struct Table<T>(pub T);

/// Deserializes `value` as a `T`; an error names the key: `prefix` followed by the
/// path inside `value` where serde stopped (`(top level)` if both are empty).
pub(crate) fn typed<T: DeserializeOwned>(
    file: &str,
    prefix: &str,
    value: &Value,
) -> Result<T, SpecError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let mut key = prefix.to_string();
        for segment in e.path().iter() {
            match segment {
                Segment::Seq { index } => {
                    let _ = write!(key, "[{index}]");
                }
                Segment::Map { key: k } | Segment::Enum { variant: k } => {
                    if !key.is_empty() {
                        key.push('.');
                    }
                    key.push_str(k);
                }
                Segment::Unknown => key.push_str(".?"),
            }
        }
        if key.is_empty() {
            key = "(top level)".into();
        }
        SpecError::Invalid {
            file: file.to_string(),
            key,
            reason: e.into_inner().to_string(),
        }
    })
}

/// A short description of a JSON value's type, for messages.
pub(crate) fn kind(v: &Value) -> String {
    match v {
        Value::Null => "nothing".into(),
        Value::Bool(b) => format!("the boolean {b}"),
        Value::Number(n) => format!("the number {n}"),
        Value::String(s) => format!("the string {s:?}"),
        Value::Array(_) => "a list".into(),
        Value::Object(_) => "a table".into(),
    }
}

/// `Some` of a key that is present, whatever its value (`null` included, which is
/// then refused by `T` rather than taken for a missing key).
fn given<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
    T::deserialize(d).map(Some)
}

/// The message for a value of the wrong kind.
fn refused<E: de::Error>(expected: &str, got: &Value) -> E {
    E::custom(format!("expected {expected}, got {}", kind(got)))
}

/// How a type of the spec takes each kind of value: a scalar (as JSON), a list or a
/// table; by default each is refused with "expected {EXPECTED}, got ...".
trait Shape<'de>: Sized {
    /// What is expected here, as the messages say it ("a string").
    const EXPECTED: &'static str;

    /// A scalar value (a boolean, number, string or nothing).
    fn scalar<E: de::Error>(v: Value) -> Result<Self, E> {
        Err(refused(Self::EXPECTED, &v))
    }

    /// A list.
    fn list<A: SeqAccess<'de>>(_: A) -> Result<Self, A::Error> {
        Err(refused(Self::EXPECTED, &Value::Array(Vec::new())))
    }

    /// A table.
    fn table<A: MapAccess<'de>>(_: A) -> Result<Self, A::Error> {
        Err(refused(Self::EXPECTED, &Value::Object(Map::new())))
    }
}

/// The visitor of every [`Shape`]: hands each kind of value to its method.
struct ShapeVisitor<T>(PhantomData<T>);

impl<'de, T: Shape<'de>> Visitor<'de> for ShapeVisitor<T> {
    type Value = T;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(T::EXPECTED)
    }

    fn visit_bool<E: de::Error>(self, v: bool) -> Result<T, E> {
        T::scalar(Value::Bool(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<T, E> {
        T::scalar(Value::from(v))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<T, E> {
        T::scalar(Value::from(v))
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<T, E> {
        T::scalar(Value::from(v))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<T, E> {
        T::scalar(Value::String(v.to_string()))
    }

    fn visit_unit<E: de::Error>(self) -> Result<T, E> {
        T::scalar(Value::Null)
    }

    fn visit_none<E: de::Error>(self) -> Result<T, E> {
        T::scalar(Value::Null)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<T, A::Error> {
        T::list(seq)
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
        T::table(map)
    }
}

/// `Deserialize` for [`Shape`] types, through [`ShapeVisitor`].
macro_rules! deserialize_by_shape {
    ($($t:ty),* $(,)?) => {$(
        impl<'de> Deserialize<'de> for $t {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                d.deserialize_any(ShapeVisitor(PhantomData))
            }
        }
    )*};
}

deserialize_by_shape!(Text, Number, Numbers, Seed, Seeds, Axis, Log);

impl<'de, const MAX: u64> Deserialize<'de> for Count<MAX> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ShapeVisitor(PhantomData))
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Table<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(ShapeVisitor(PhantomData))
    }
}

impl<'de> Shape<'de> for Text {
    const EXPECTED: &'static str = "a string";

    fn scalar<E: de::Error>(v: Value) -> Result<Self, E> {
        match v {
            Value::String(s) => Ok(Text(s)),
            other => Err(refused(Self::EXPECTED, &other)),
        }
    }
}

impl<'de> Shape<'de> for Number {
    const EXPECTED: &'static str = "a number";

    fn scalar<E: de::Error>(v: Value) -> Result<Self, E> {
        match v.as_f64().filter(|x| x.is_finite()) {
            Some(x) => Ok(Number(x)),
            None => Err(refused(Self::EXPECTED, &v)),
        }
    }
}

impl<'de, const MAX: u64> Shape<'de> for Count<MAX> {
    // Not used: `scalar` words the range itself.
    const EXPECTED: &'static str = "an integer";

    fn scalar<E: de::Error>(v: Value) -> Result<Self, E> {
        Self::from_value(&v)
            .map_err(|got| E::custom(format!("expected an integer in 1..={MAX}, got {got}")))
    }

    fn list<A: SeqAccess<'de>>(_: A) -> Result<Self, A::Error> {
        Err(de::Error::custom(format!(
            "expected an integer in 1..={MAX}, got a list"
        )))
    }

    fn table<A: MapAccess<'de>>(_: A) -> Result<Self, A::Error> {
        Err(de::Error::custom(format!(
            "expected an integer in 1..={MAX}, got a table"
        )))
    }
}

impl<const MAX: u64> Count<MAX> {
    /// The count in `v`, or the kind of `v` for the message.
    fn from_value(v: &Value) -> Result<Self, String> {
        match v.as_u64() {
            Some(n) if (1..=MAX).contains(&n) => Ok(Count(n)),
            _ => Err(kind(v)),
        }
    }
}

impl<'de> Shape<'de> for Seed {
    const EXPECTED: &'static str = "a non-negative integer";

    fn scalar<E: de::Error>(v: Value) -> Result<Self, E> {
        v.as_u64()
            .map(Seed)
            .ok_or_else(|| refused(Self::EXPECTED, &v))
    }
}

/// The elements of a list, each deserialized as `T` (so that an error names its index).
fn elements<'de, T: Deserialize<'de>, A: SeqAccess<'de>>(mut seq: A) -> Result<Vec<T>, A::Error> {
    let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1 << 16));
    while let Some(x) = seq.next_element::<T>()? {
        out.push(x);
    }
    Ok(out)
}

impl<'de> Shape<'de> for Numbers {
    const EXPECTED: &'static str = "a list of numbers (e.g. [10.0])";

    fn list<A: SeqAccess<'de>>(seq: A) -> Result<Self, A::Error> {
        let xs: Vec<Number> = elements(seq)?;
        Ok(Numbers(xs.into_iter().map(|x| x.0).collect()))
    }
}

impl<'de> Shape<'de> for Seeds {
    // Not used: `scalar` and `table` word it themselves.
    const EXPECTED: &'static str = "a count or a list of seeds";

    fn scalar<E: de::Error>(v: Value) -> Result<Self, E> {
        Count::<{ MAX_AXIS_VALUES as u64 }>::from_value(&v)
            .map(|c| Seeds::Count(c.0))
            .map_err(|got| {
                E::custom(format!(
                    "expected a count in 1..={MAX_AXIS_VALUES} or a list of seeds, got {got}"
                ))
            })
    }

    fn list<A: SeqAccess<'de>>(seq: A) -> Result<Self, A::Error> {
        let xs: Vec<Seed> = elements(seq)?;
        Ok(Seeds::List(xs.into_iter().map(|s| s.0).collect()))
    }

    fn table<A: MapAccess<'de>>(_: A) -> Result<Self, A::Error> {
        Self::scalar(Value::Object(Map::new()))
    }
}

impl<'de> Shape<'de> for Axis {
    const EXPECTED: &'static str = "a list, {from, to, step} or {log = [a, b, n]}";

    fn list<A: SeqAccess<'de>>(seq: A) -> Result<Self, A::Error> {
        let xs: Vec<Number> = elements(seq)?;
        Ok(Axis::List(xs.into_iter().map(|x| x.0).collect()))
    }

    fn table<A: MapAccess<'de>>(map: A) -> Result<Self, A::Error> {
        AxisTable::deserialize(MapAccessDeserializer::new(map)).map(Axis::Table)
    }
}

impl<'de> Shape<'de> for Log {
    const EXPECTED: &'static str = "[first, last, count]";

    fn list<A: SeqAccess<'de>>(mut seq: A) -> Result<Self, A::Error> {
        // The value deserializer knows the length; anything but three is refused whole.
        if seq.size_hint() != Some(3) {
            return Err(refused(Self::EXPECTED, &Value::Array(Vec::new())));
        }
        let short = || refused(Self::EXPECTED, &Value::Array(Vec::new()));
        let first = seq.next_element::<Number>()?.ok_or_else(short)?;
        let last = seq.next_element::<Number>()?.ok_or_else(short)?;
        let count = seq
            .next_element::<Count<{ MAX_AXIS_VALUES as u64 }>>()?
            .ok_or_else(short)?;
        if seq.next_element::<IgnoredAny>()?.is_some() {
            return Err(short());
        }
        Ok(Log {
            first: first.0,
            last: last.0,
            count: count.0,
        })
    }
}

impl<'de, T: Deserialize<'de>> Shape<'de> for Table<T> {
    const EXPECTED: &'static str = "a table";

    fn table<A: MapAccess<'de>>(map: A) -> Result<Self, A::Error> {
        T::deserialize(MapAccessDeserializer::new(map)).map(Table)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse<T: DeserializeOwned>(json: &str) -> Result<T, String> {
        let v: Value = serde_json::from_str(json).unwrap();
        typed::<T>("f", "k", &v).map_err(|e| e.to_string())
    }

    #[test]
    fn errors_name_the_path_inside_the_value() {
        let e = parse::<Axis>(r#"{"log": [1, 2, 1.5]}"#).unwrap_err();
        assert_eq!(
            e,
            "f: k.log[2]: expected an integer in 1..=10000, got the number 1.5"
        );
        let e = parse::<Numbers>(r#"[1, "3"]"#).unwrap_err();
        assert_eq!(e, "f: k[1]: expected a number, got the string \"3\"");
        let e = parse::<Axis>(r#"{"from": null}"#).unwrap_err();
        assert_eq!(e, "f: k.from: expected a number, got nothing");
    }

    #[test]
    fn the_top_level_is_named_when_there_is_no_key() {
        let v = Value::from(3);
        let e = typed::<Table<SpecFile>>("f", "", &v).unwrap_err();
        assert_eq!(
            e.to_string(),
            "f: (top level): expected a table, got the number 3"
        );
    }

    #[test]
    fn unknown_keys_are_collected_not_refused() {
        let t: AxisTable = parse(r#"{"from": 1, "stride": 2}"#).unwrap();
        assert_eq!(t.from.map(|x| x.0), Some(1.0));
        assert_eq!(t.unknown.keys().collect::<Vec<_>>(), ["stride"]);
        let s: SweepFile = parse(r#"{"radius": [3], "eps_th": [0.1]}"#).unwrap();
        assert_eq!(s.radius.map(|r| r.0), Some(vec![3.0]));
        assert_eq!(s.model["eps_th"], serde_json::json!([0.1]));
    }

    #[test]
    fn seeds_are_a_count_or_a_list() {
        assert!(matches!(parse::<Seeds>("3"), Ok(Seeds::Count(3))));
        assert!(matches!(parse::<Seeds>("[4, 2]"), Ok(Seeds::List(v)) if v == [4, 2]));
        let e = parse::<Seeds>("0").unwrap_err();
        assert_eq!(
            e,
            "f: k: expected a count in 1..=10000 or a list of seeds, got the number 0"
        );
    }
}
