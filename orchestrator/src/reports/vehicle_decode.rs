//! One-pass decoding of a `/vehicle` record ([`cosim::observers::mcap_log::VehicleRecord`]): its
//! step, time and [`VehicleSignals`] read straight from the JSON object, optionally only some of
//! the signals' fields. Decoding a `VehicleRecord` itself costs more: its `#[serde(flatten)]`
//! buffers every value of the object (serde's `Content`) before the signals are built from them.
//!
//! The signals are decoded by their own `Deserialize` (no field is named here). All fields: the
//! object's keys pass through a filter that takes `step` and `t_s` out. Some fields: the object
//! is read only up to the last of the kept keys (and `step`, `t_s`), every other value skipped
//! (scanned, not parsed), the kept values parsed as the signals' own decoding parses them; the
//! signals are then built by their `Deserialize` from those values and NaN of its shape for
//! every other field, so that a field read but not asked for shows as NaN, not as a number.

use schemas::wire::VehicleSignals;
use serde::de::{
    DeserializeSeed, Deserializer, Error as _, IgnoredAny, IntoDeserializer, MapAccess, SeqAccess,
    Visitor,
};
use std::borrow::Cow;

/// Decodes a `/vehicle` record: step, time (s) and signals; `keep`: the only signal fields to
/// decode (by their JSON keys; the others are NaN), `None`: all of them.
pub fn decode(
    data: &[u8],
    keep: Option<&[&str]>,
) -> serde_json::Result<(u64, f64, VehicleSignals)> {
    let mut head = Head::default();
    let signals = match keep {
        None => {
            let mut de = serde_json::Deserializer::from_slice(data);
            let s = <VehicleSignals as serde::Deserialize>::deserialize(Record {
                de: &mut de,
                head: &mut head,
            })?;
            de.end()?;
            s
        }
        Some(keep) => {
            let mut kept: Vec<(&str, Number)> = Vec::with_capacity(keep.len());
            let mut all_read = false;
            let mut de = serde_json::Deserializer::from_slice(data);
            match serde::de::Deserializer::deserialize_map(
                &mut de,
                Sparse {
                    keep,
                    kept: &mut kept,
                    head: &mut head,
                    all_read: &mut all_read,
                },
            ) {
                // Every kept key (and the step and time) read: the rest of the object is not.
                Err(_) if all_read => {}
                Err(e) => return Err(e),
                Ok(()) => de.end()?,
            }
            if let Some(k) = keep.iter().find(|k| !kept.iter().any(|(n, _)| n == *k)) {
                return Err(serde_json::Error::custom(format_args!(
                    "missing field `{k}`"
                )));
            }
            <VehicleSignals as serde::Deserialize>::deserialize(Built { kept: &kept })?
        }
    };
    match head {
        Head {
            step: Some(step),
            t_s: Some(t_s),
        } => Ok((step, t_s, signals)),
        Head { step: None, .. } => Err(serde_json::Error::missing_field("step")),
        Head { t_s: None, .. } => Err(serde_json::Error::missing_field("t_s")),
    }
}

/// A kept value: a number or an array of numbers, each parsed as `f64`.
enum Number {
    One(f64),
    Many(Vec<f64>),
}

impl<'de> serde::Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Number;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or an array of numbers")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Number, E> {
                Ok(Number::One(v))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Number, E> {
                Ok(Number::One(v as f64))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Number, E> {
                Ok(Number::One(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut a: A) -> Result<Number, A::Error> {
                let mut v = Vec::with_capacity(a.size_hint().unwrap_or(8));
                while let Some(x) = a.next_element::<f64>()? {
                    v.push(x);
                }
                Ok(Number::Many(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// Reads `step`, `t_s` and the kept keys' values of the record, stopping (with an error, and
/// `all_read` set) once it has them all.
struct Sparse<'a, 'k> {
    keep: &'k [&'k str],
    kept: &'a mut Vec<(&'k str, Number)>,
    head: &'a mut Head,
    all_read: &'a mut bool,
}

impl<'de, 'k> Visitor<'de> for Sparse<'_, 'k> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a /vehicle record (a JSON object)")
    }
    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        while let Some(Key(k)) = map.next_key::<Key>()? {
            match k.as_ref() {
                "step" => self.head.step = Some(map.next_value()?),
                "t_s" => self.head.t_s = Some(map.next_value()?),
                k => match self.keep.iter().find(|x| **x == k) {
                    Some(x) => self.kept.push((x, map.next_value()?)),
                    None => {
                        map.next_value::<IgnoredAny>()?;
                    }
                },
            }
            if self.head.step.is_some()
                && self.head.t_s.is_some()
                && self.kept.len() == self.keep.len()
            {
                *self.all_read = true;
                return Err(A::Error::custom("every kept field read"));
            }
        }
        Ok(())
    }
}

/// The signals' fields in their own order: the kept values, NaN for the others.
struct Built<'a, 'k> {
    kept: &'a [(&'k str, Number)],
}

impl<'de> Deserializer<'de> for Built<'_, '_> {
    type Error = serde_json::Error;
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, Self::Error> {
        visitor.visit_map(BuiltMap {
            kept: self.kept,
            fields: fields.iter(),
            value: None,
        })
    }
    fn deserialize_any<V: Visitor<'de>>(self, _visitor: V) -> Result<V::Value, Self::Error> {
        Err(serde_json::Error::custom(
            "the signals are built as a struct",
        ))
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier ignored_any
    }
}

struct BuiltMap<'a, 'k> {
    kept: &'a [(&'k str, Number)],
    fields: std::slice::Iter<'static, &'static str>,
    value: Option<&'a Number>,
}

impl<'de> MapAccess<'de> for BuiltMap<'_, '_> {
    type Error = serde_json::Error;
    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, Self::Error> {
        let Some(f) = self.fields.next() else {
            return Ok(None);
        };
        self.value = self.kept.iter().find(|(k, _)| k == f).map(|(_, v)| v);
        seed.deserialize(<&str as IntoDeserializer<Self::Error>>::into_deserializer(
            f,
        ))
        .map(Some)
    }
    fn next_value_seed<S: DeserializeSeed<'de>>(
        &mut self,
        seed: S,
    ) -> Result<S::Value, Self::Error> {
        match self.value.take() {
            None => seed.deserialize(Nan(std::marker::PhantomData)),
            Some(Number::One(x)) => seed.deserialize(
                <f64 as IntoDeserializer<Self::Error>>::into_deserializer(*x),
            ),
            Some(Number::Many(v)) => {
                seed.deserialize(serde::de::value::SeqDeserializer::new(v.iter().copied()))
            }
        }
    }
}

#[derive(Default)]
struct Head {
    step: Option<u64>,
    t_s: Option<f64>,
}

/// The record as a deserializer of the signals: a map whose `step` and `t_s` are taken out.
struct Record<'h, D> {
    de: D,
    head: &'h mut Head,
}

impl<'de, D: Deserializer<'de>> Deserializer<'de> for Record<'_, D> {
    type Error = D::Error;
    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, D::Error> {
        self.de.deserialize_map(Filter {
            visitor,
            head: self.head,
        })
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map struct enum identifier ignored_any
    }
}

/// Visits the record's map, handing the signals' visitor the filtered map.
struct Filter<'h, V> {
    visitor: V,
    head: &'h mut Head,
}

impl<'de, V: Visitor<'de>> Visitor<'de> for Filter<'_, V> {
    type Value = V::Value;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a /vehicle record (a JSON object)")
    }
    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<V::Value, A::Error> {
        self.visitor.visit_map(FilteredMap {
            map,
            head: self.head,
        })
    }
}

struct FilteredMap<'h, A> {
    map: A,
    head: &'h mut Head,
}

/// A map key, borrowed from the input where it can be.
struct Key<'de>(Cow<'de, str>);

impl<'de> serde::Deserialize<'de> for Key<'de> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct KeyVisitor;
        impl<'de> Visitor<'de> for KeyVisitor {
            type Value = Key<'de>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a key")
            }
            fn visit_borrowed_str<E>(self, v: &'de str) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Borrowed(v)))
            }
            fn visit_str<E>(self, v: &str) -> Result<Key<'de>, E> {
                Ok(Key(Cow::Owned(v.to_string())))
            }
        }
        d.deserialize_str(KeyVisitor)
    }
}

impl<'de, A: MapAccess<'de>> MapAccess<'de> for FilteredMap<'_, A> {
    type Error = A::Error;
    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, A::Error> {
        loop {
            let Some(Key(k)) = self.map.next_key::<Key>()? else {
                return Ok(None);
            };
            match k.as_ref() {
                "step" => self.head.step = Some(self.map.next_value()?),
                "t_s" => self.head.t_s = Some(self.map.next_value()?),
                k => return seed.deserialize(k.into_deserializer()).map(Some),
            }
        }
    }
    fn next_value_seed<S: DeserializeSeed<'de>>(&mut self, seed: S) -> Result<S::Value, A::Error> {
        self.map.next_value_seed(seed)
    }
}

/// NaN of whatever shape is asked: a number, or a tuple (array) of them.
struct Nan<E>(std::marker::PhantomData<E>);

impl<'de, E: serde::de::Error> Deserializer<'de> for Nan<E> {
    type Error = E;
    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, E> {
        visitor.visit_f64(f64::NAN)
    }
    fn deserialize_tuple<V: Visitor<'de>>(self, len: usize, visitor: V) -> Result<V::Value, E> {
        visitor.visit_seq(NanSeq {
            left: len,
            e: std::marker::PhantomData,
        })
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf option unit unit_struct newtype_struct seq tuple_struct map struct enum identifier ignored_any
    }
}

struct NanSeq<E> {
    left: usize,
    e: std::marker::PhantomData<E>,
}

impl<'de, E: serde::de::Error> SeqAccess<'de> for NanSeq<E> {
    type Error = E;
    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, E> {
        if self.left == 0 {
            return Ok(None);
        }
        self.left -= 1;
        seed.deserialize(Nan(self.e)).map(Some)
    }
    fn size_hint(&self) -> Option<usize> {
        Some(self.left)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cosim::observers::mcap_log::VehicleRecord;

    /// A record whose every value differs (and is not a round decimal), as the log writes it.
    fn record() -> (VehicleRecord, Vec<u8>) {
        let mut k = 0.0f64;
        let mut next = || {
            k += 1.0;
            (k * 0.7316).sin() * 10f64.powi((k as i32 % 9) - 4)
        };
        let mut s = VehicleSignals::default();
        // Every field through its bytes' positions: fill the JSON of the default with distinct values.
        let mut v = serde_json::to_value(s).unwrap();
        for (_, x) in v.as_object_mut().unwrap().iter_mut() {
            match x {
                serde_json::Value::Array(a) => a.iter_mut().for_each(|e| *e = next().into()),
                e => *e = next().into(),
            }
        }
        s = serde_json::from_value(v).unwrap();
        let r = VehicleRecord {
            step: 123_456,
            t_s: 12.345_678_9,
            damper_force_applied_n: [next(), next(), next(), next()],
            damper_force_applied_end_n: [next(), next(), next(), next()],
            signals: s,
        };
        let json = serde_json::to_vec(&r).unwrap();
        (r, json)
    }

    /// Validated against serde's own decoding of a `VehicleRecord` (flatten) of the same bytes:
    /// the same step, time and signals, bit for bit.
    #[test]
    fn decodes_what_a_vehicle_record_decodes() {
        let (r, json) = record();
        let by_serde: VehicleRecord = serde_json::from_slice(&json).unwrap();
        assert_eq!(
            by_serde, r,
            "the record does not round-trip through serde itself"
        );
        let (step, t, s) = decode(&json, None).unwrap();
        assert_eq!((step, t.to_bits()), (r.step, r.t_s.to_bits()));
        assert_eq!(s, r.signals);
        assert_ne!(s, VehicleSignals::default());
    }

    /// Only the kept fields are decoded (equal to serde's), every other is NaN.
    #[test]
    fn decodes_only_the_kept_fields() {
        let (r, json) = record();
        let (step, t, s) = decode(
            &json,
            Some(&["carbody_lateral_accel_m_per_s2", "distance_m"]),
        )
        .unwrap();
        assert_eq!((step, t.to_bits()), (r.step, r.t_s.to_bits()));
        assert_eq!(
            s.carbody_lateral_accel_m_per_s2,
            r.signals.carbody_lateral_accel_m_per_s2
        );
        assert_eq!(s.distance_m, r.signals.distance_m);
        assert!(
            s.speed_m_per_s.is_nan()
                && s.wheel_lateral_force_n.iter().all(|x| x.is_nan())
                && s.frame_lateral_accel_m_per_s2.iter().all(|x| x.is_nan()),
            "{s:?}"
        );
    }

    /// A record without its step or time, or with a bad value, is an error naming it.
    #[test]
    fn refuses_incomplete_or_bad_records() {
        let (_, json) = record();
        let text = String::from_utf8(json).unwrap();
        let no_step = text.replacen("\"step\":123456,", "", 1);
        assert!(
            decode(no_step.as_bytes(), None)
                .unwrap_err()
                .to_string()
                .contains("step"),
            "{no_step}"
        );
        let no_t = text.replacen("\"t_s\":12.3456789,", "", 1);
        assert_ne!(no_t, text);
        assert!(
            decode(no_t.as_bytes(), None)
                .unwrap_err()
                .to_string()
                .contains("t_s")
        );
        let bad = text.replacen("\"distance_m\":", "\"distance_m\":\"x\",\"z\":", 1);
        assert!(decode(bad.as_bytes(), None).is_err());
        assert!(
            decode(b"{\"step\":1,\"t_s\":0.1}", None)
                .unwrap_err()
                .to_string()
                .contains("missing field")
        );
        // Some fields: a kept field missing or of the wrong shape, or no step, is an error.
        let keep: &[&str] = &["frame_lateral_accel_m_per_s2"];
        assert!(decode(text.as_bytes(), Some(keep)).is_ok());
        assert!(
            decode(no_step.as_bytes(), Some(keep))
                .unwrap_err()
                .to_string()
                .contains("step")
        );
        let no_frame = text.replacen(
            "\"frame_lateral_accel_m_per_s2\":",
            "\"frame_lateral_accel_m_per_s2_x\":",
            1,
        );
        assert_ne!(no_frame, text);
        assert!(
            decode(no_frame.as_bytes(), Some(keep))
                .unwrap_err()
                .to_string()
                .contains("frame_lateral_accel_m_per_s2")
        );
        let scalar = text.replacen(
            "\"frame_lateral_accel_m_per_s2\":[",
            "\"frame_lateral_accel_m_per_s2\":1.5,\"z\":[",
            1,
        );
        assert!(
            decode(scalar.as_bytes(), Some(keep)).is_err(),
            "an array field given a number"
        );
        assert!(
            decode(b"[1, 2]", Some(keep)).is_err() && decode(b"{\"step\":1,", Some(keep)).is_err()
        );
    }
}
