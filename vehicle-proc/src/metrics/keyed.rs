//! Per-position, per-wheelset and per-frame metrics as JSON objects keyed by name, and the
//! metrics' units and definitions.
//!
//! In Rust a per-position metric is a `[f64; 4]` indexed by [`schemas::Position::index`]; in the
//! metrics JSON (and the `/metrics` MCAP record) it is an object keyed by the position's name, so
//! that a reader does not have to know an order:
//!
//! ```json
//! "yaw_damper_force_max_n": {"front-left": 3120.5, "front-right": 2980.1, "rear-left": 3301.7, "rear-right": 3211.0},
//! "yq_max": {"wheelset-1": 0.277, "wheelset-2": 0.121, "wheelset-3": 0.254, "wheelset-4": 0.118},
//! "frame_lateral_accel_max_mps2": {"frame-1": 1.92, "frame-2": 1.71}
//! ```
//!
//! Reading accepts the object (every key, no other) and, for files written before the keys, the
//! bare list in index order. [`meta`] gives each metric's unit, definition and keys.

use schemars::JsonSchema;
use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserializer, Serializer};
use std::collections::BTreeMap;
use std::fmt;

/// Keys of the per-position metrics: [`schemas::Position::name`] in index order.
pub const POSITION_KEYS: [&str; 4] = ["front-left", "front-right", "rear-left", "rear-right"];
/// Keys of the per-wheelset metrics: wheelsets numbered 1–4 from the front of the vehicle.
pub const WHEELSET_KEYS: [&str; 4] = ["wheelset-1", "wheelset-2", "wheelset-3", "wheelset-4"];
/// Keys of the per-frame metrics: bogie frames 1 (front) and 2.
pub const FRAME_KEYS: [&str; 2] = ["frame-1", "frame-2"];

fn serialize<S: Serializer, const N: usize>(
    v: &[f64; N],
    keys: &[&'static str; N],
    s: S,
) -> Result<S::Ok, S::Error> {
    let mut m = s.serialize_map(Some(N))?;
    for (k, x) in keys.iter().zip(v) {
        m.serialize_entry(k, x)?;
    }
    m.end()
}

struct KeyedVisitor<const N: usize>(&'static [&'static str; N]);

impl<'de, const N: usize> Visitor<'de> for KeyedVisitor<N> {
    type Value = [f64; N];
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "an object with the keys {}", self.0.join(", "))
    }
    fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<[f64; N], A::Error> {
        let mut out = [None; N];
        while let Some(k) = m.next_key::<String>()? {
            let Some(i) = self.0.iter().position(|name| *name == k) else {
                return Err(de::Error::unknown_field(&k, &self.0[..]));
            };
            if out[i].is_some() {
                return Err(de::Error::custom(format_args!("duplicate key `{k}`")));
            }
            out[i] = Some(m.next_value::<f64>()?);
        }
        let mut v = [0.0; N];
        for (i, x) in out.into_iter().enumerate() {
            v[i] = x.ok_or_else(|| de::Error::missing_field(self.0[i]))?;
        }
        Ok(v)
    }
    /// The bare list of files written before the keys, in index order.
    fn visit_seq<A: SeqAccess<'de>>(self, mut s: A) -> Result<[f64; N], A::Error> {
        let mut v = [0.0; N];
        for (i, x) in v.iter_mut().enumerate() {
            *x = s
                .next_element()?
                .ok_or_else(|| de::Error::invalid_length(i, &self))?;
        }
        if s.next_element::<de::IgnoredAny>()?.is_some() {
            return Err(de::Error::invalid_length(N + 1, &self));
        }
        Ok(v)
    }
}

macro_rules! keyed_module {
    ($module:ident, $schema:ident, $n:literal, $keys:ident, $what:literal,
     $($field:ident => $key:literal: $doc:literal),+ $(,)?) => {
        #[doc = concat!("`#[serde(with)]` module: a `[f64; ", stringify!($n), "]` as an object keyed by ", $what, " ([`", stringify!($keys), "`]).")]
        pub mod $module {
            use super::*;
            pub fn serialize<S: Serializer>(v: &[f64; $n], s: S) -> Result<S::Ok, S::Error> {
                super::serialize(v, &$keys, s)
            }
            pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; $n], D::Error> {
                d.deserialize_any(KeyedVisitor(&$keys))
            }
        }
        #[doc = concat!("The JSON Schema of a value per ", $what, " (`#[schemars(with)]`).")]
        #[derive(JsonSchema)]
        #[allow(dead_code)]
        #[schemars(deny_unknown_fields)]
        pub struct $schema {
            $(
                #[doc = $doc]
                #[schemars(rename = $key)]
                $field: f64,
            )+
        }
    };
}

keyed_module!(per_position, PerPosition, 4, POSITION_KEYS, "damper position",
    front_left => "front-left": "Front (leading) bogie, left (+y) damper.",
    front_right => "front-right": "Front bogie, right damper.",
    rear_left => "rear-left": "Rear bogie, left damper.",
    rear_right => "rear-right": "Rear bogie, right damper.",
);
keyed_module!(per_wheelset, PerWheelset, 4, WHEELSET_KEYS, "wheelset",
    w1 => "wheelset-1": "Leading wheelset (front bogie).",
    w2 => "wheelset-2": "Second wheelset (front bogie).",
    w3 => "wheelset-3": "Third wheelset (rear bogie).",
    w4 => "wheelset-4": "Trailing wheelset (rear bogie).",
);
keyed_module!(per_frame, PerFrame, 2, FRAME_KEYS, "bogie frame",
    f1 => "frame-1": "Front bogie frame.",
    f2 => "frame-2": "Rear bogie frame.",
);

/// One metric's entry in the `meta` block of the metrics JSON.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, JsonSchema)]
pub struct MetricMeta {
    /// SI unit of the value (`1` for a ratio or an index).
    pub unit: String,
    /// The metric's definition: its doc comment in `vehicle-proc/src/metrics/mod.rs`.
    pub definition: String,
    /// For a metric per position, wheelset or frame: its object's keys, in index order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub keys: Vec<String>,
}

/// Unit of every metric, by field name. A closed list: the `meta_covers_every_metric` test fails
/// when a metric is added without its unit.
const UNITS: &[(&str, &str)] = &[
    ("ride_index_lateral", "1"),
    ("ride_index_window_s", "s"),
    ("carbody_lateral_accel_rms_mps2", "m/s^2"),
    ("carbody_lateral_accel_psd_peak", "(m/s^2)^2/Hz"),
    ("carbody_lateral_accel_psd_peak_hz", "Hz"),
    ("psd_resolution_hz", "Hz"),
    ("frame_lateral_accel_psd_peak", "(m/s^2)^2/Hz"),
    ("frame_lateral_accel_psd_peak_hz", "Hz"),
    ("frame_lateral_accel_max_mps2", "m/s^2"),
    ("wheelset_lateral_force_max_n", "N"),
    ("yq_max", "1"),
    ("yaw_damper_force_max_n", "N"),
    ("fsd_aux_travel_max_m", "m"),
    ("fsd_bypass_open_fraction", "1"),
];

/// The `meta` block: every metric of [`super::Metrics`] with its unit, its definition (from the
/// JSON Schema, that is the field's doc comment) and, for a keyed metric, its keys.
pub fn meta() -> BTreeMap<String, MetricMeta> {
    let schema = schemars::schema_for!(super::Metrics);
    let value = schema.as_value();
    let props = value
        .get("properties")
        .and_then(|p| p.as_object())
        .cloned()
        .unwrap_or_default();
    props
        .into_iter()
        .map(|(name, p)| {
            let unit = UNITS
                .iter()
                .find(|(n, _)| *n == name)
                .map_or("", |(_, u)| u)
                .to_string();
            let definition = schemas::doc::plain(
                p.get("description")
                    .and_then(|d| d.as_str())
                    .unwrap_or_default(),
            );
            // A keyed metric's schema is a reference to its object's schema (`$defs`).
            let keys: &[&str] = match p.get("$ref").and_then(|r| r.as_str()) {
                Some(r) if r.ends_with("/PerPosition") => &POSITION_KEYS,
                Some(r) if r.ends_with("/PerWheelset") => &WHEELSET_KEYS,
                Some(r) if r.ends_with("/PerFrame") => &FRAME_KEYS,
                _ => &[],
            };
            let keys = keys.iter().map(|k| k.to_string()).collect();
            (
                name,
                MetricMeta {
                    unit,
                    definition,
                    keys,
                },
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::Metrics;

    fn sample() -> Metrics {
        Metrics {
            ride_index_lateral: 2.1,
            ride_index_window_s: 14.4,
            carbody_lateral_accel_rms_mps2: 0.1,
            carbody_lateral_accel_psd_peak: 1e-3,
            carbody_lateral_accel_psd_peak_hz: 1.25,
            psd_resolution_hz: 0.125,
            frame_lateral_accel_psd_peak: [0.5, 0.25],
            frame_lateral_accel_psd_peak_hz: [6.0, 1.5],
            frame_lateral_accel_max_mps2: [1.5, 1.25],
            wheelset_lateral_force_max_n: [1.0, 2.0, 3.0, 4.0],
            yq_max: [0.25, 0.125, 0.5, 0.0625],
            yaw_damper_force_max_n: [10.0, 20.0, 30.0, 40.0],
            fsd_aux_travel_max_m: [1e-3, 2e-3, 3e-3, 4e-3],
            fsd_bypass_open_fraction: [0.5, 0.0, 0.25, 1.0],
        }
    }

    /// Per-position values are written under the position names of the scenario files and the
    /// CLI (`schemas::Position::name`), each in its own place, and read back equal.
    #[test]
    fn keyed_objects_name_every_position_wheelset_and_frame() {
        let m = sample();
        let v = serde_json::to_value(m).unwrap();
        for p in schemas::Position::ALL {
            assert_eq!(
                v["yaw_damper_force_max_n"][p.name()].as_f64(),
                Some(m.yaw_damper_force_max_n[p.index()]),
                "{}",
                p.name()
            );
        }
        assert_eq!(v["yq_max"]["wheelset-3"].as_f64(), Some(0.5));
        assert_eq!(
            v["frame_lateral_accel_max_mps2"]["frame-2"].as_f64(),
            Some(1.25)
        );
        let back: Metrics = serde_json::from_value(v).unwrap();
        assert_eq!(back, m);
    }

    /// Files written before the keys (bare lists in index order) still read; a missing, unknown
    /// or duplicate key, or a list of the wrong length, is refused with the key named.
    #[test]
    fn reading_accepts_old_lists_and_names_bad_keys() {
        let m = sample();
        let mut v = serde_json::to_value(m).unwrap();
        v["yq_max"] = serde_json::json!([0.25, 0.125, 0.5, 0.0625]);
        assert_eq!(serde_json::from_value::<Metrics>(v.clone()).unwrap(), m);
        v["yq_max"] = serde_json::json!([0.25, 0.125, 0.5]);
        let e = serde_json::from_value::<Metrics>(v.clone())
            .unwrap_err()
            .to_string();
        assert!(e.contains("invalid length 3"), "{e}");
        v["yq_max"] = serde_json::json!({"wheelset-1": 0.1, "wheelset-2": 0.1, "wheelset-3": 0.1});
        let e = serde_json::from_value::<Metrics>(v.clone())
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing field `wheelset-4`"), "{e}");
        v["yq_max"] = serde_json::json!({"wheelset-1": 0.1, "wheelset-2": 0.1, "wheelset-3": 0.1, "wheelset-5": 0.1});
        let e = serde_json::from_value::<Metrics>(v)
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `wheelset-5`"), "{e}");
        let text = serde_json::to_string(&m)
            .unwrap()
            .replace("\"front-right\":20.0", "\"front-left\":20.0");
        let e = serde_json::from_str::<Metrics>(&text)
            .unwrap_err()
            .to_string();
        assert!(e.contains("duplicate key `front-left`"), "{e}");
    }

    /// Every metric has a unit and a definition in the meta block, keyed metrics their keys in
    /// index order; the JSON Schema describes the objects with exactly those keys.
    #[test]
    fn meta_covers_every_metric() {
        let fields: Vec<String> = serde_json::to_value(sample())
            .unwrap()
            .as_object()
            .unwrap()
            .keys()
            .cloned()
            .collect();
        let meta = meta();
        assert_eq!(meta.keys().cloned().collect::<Vec<_>>(), {
            let mut f = fields.clone();
            f.sort();
            f
        });
        for (name, m) in &meta {
            assert!(!m.unit.is_empty(), "{name}: no unit");
            assert!(m.definition.len() > 20, "{name}: no definition");
            assert!(
                !m.definition.contains('\n') && !m.definition.contains("[`"),
                "{name}: {}",
                m.definition
            );
        }
        assert_eq!(meta["yaw_damper_force_max_n"].keys, POSITION_KEYS);
        assert_eq!(meta["yq_max"].keys, WHEELSET_KEYS);
        assert_eq!(meta["frame_lateral_accel_psd_peak_hz"].keys, FRAME_KEYS);
        assert!(meta["ride_index_lateral"].keys.is_empty());
        let schema = schemars::schema_for!(Metrics);
        for (def, keys) in [
            ("PerPosition", &POSITION_KEYS[..]),
            ("PerWheelset", &WHEELSET_KEYS[..]),
            ("PerFrame", &FRAME_KEYS[..]),
        ] {
            let props = schema.as_value()["$defs"][def]["properties"]
                .as_object()
                .unwrap();
            let mut got: Vec<&str> = props.keys().map(String::as_str).collect();
            let mut want = keys.to_vec();
            got.sort();
            want.sort();
            assert_eq!(got, want, "{def}");
        }
        assert_eq!(UNITS.len(), fields.len());
    }
}
