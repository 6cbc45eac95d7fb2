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

/// An f64 that (de)serializes as above.
#[derive(Debug, Clone, Copy)]
pub struct Json(pub f64);

impl Serialize for Json {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        to_repr(self.0).serialize(s)
    }
}

impl<'de> Deserialize<'de> for Json {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Json, D::Error> {
        from_repr(Repr::deserialize(d)?).map(Json)
    }
}
