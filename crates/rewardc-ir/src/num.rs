//! JSON for f64 that survives non-finite values: `"NaN"`, `"inf"`, `"-inf"`.

use serde::{de, Deserialize, Deserializer, Serialize, Serializer};

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum Repr {
    Num(f64),
    Text(String),
}

fn to_repr(x: f64) -> Repr {
    if x.is_nan() {
        Repr::Text("NaN".into())
    } else if x.is_infinite() {
        Repr::Text(if x > 0.0 { "inf" } else { "-inf" }.into())
    } else {
        Repr::Num(x)
    }
}

fn from_repr<E: de::Error>(r: Repr) -> Result<f64, E> {
    match r {
        Repr::Num(x) => Ok(x),
        Repr::Text(s) => match s.as_str() {
            "NaN" | "nan" => Ok(f64::NAN),
            "inf" | "+inf" => Ok(f64::INFINITY),
            "-inf" => Ok(f64::NEG_INFINITY),
            _ => Err(E::custom(format!("expected a number, got {s:?}"))),
        },
    }
}

pub mod f64_json {
    use super::*;
    pub fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        to_repr(*x).serialize(s)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        from_repr(Repr::deserialize(d)?)
    }
}

pub mod vec3_json {
    use super::*;
    pub fn serialize<S: Serializer>(v: &[f64; 3], s: S) -> Result<S::Ok, S::Error> {
        [to_repr(v[0]), to_repr(v[1]), to_repr(v[2])].serialize(s)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
        let [x, y, z] = <[Repr; 3]>::deserialize(d)?;
        Ok([from_repr(x)?, from_repr(y)?, from_repr(z)?])
    }
}
