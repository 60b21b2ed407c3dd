//! A scene file as TOML holds it, before any value is checked: the raw
//! tables, the keys each accepts, and TOML errors turned into one line that
//! names the key.

use anyhow::{Result, anyhow};
use serde::Deserialize;
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScene {
    pub(super) system: RawSystem,
    pub(super) initial: Option<RawInitial>,
    pub(super) stage: Option<Vec<RawStage>>,
    pub(super) output: Option<RawOutput>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSystem {
    pub(super) n: i64,
    #[serde(rename = "box")]
    pub(super) box_length: Option<f64>,
    pub(super) seed: Option<i64>,
    pub(super) diameter: Option<f64>,
    pub(super) sizes: Option<RawSizes>,
    pub(super) intruder: Option<Vec<RawIntruder>>,
    pub(super) container: Option<RawContainer>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawContainer {
    pub(super) kind: String,
    pub(super) walls: Option<String>,
    pub(super) width: Option<f64>,
    pub(super) diameter: Option<f64>,
    pub(super) sides: Option<i64>,
    pub(super) angle: Option<f64>,
    pub(super) height: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSizes {
    pub(super) kind: String,
    pub(super) by: Option<String>,
    pub(super) diameters: Option<Vec<f64>>,
    pub(super) fractions: Option<Vec<f64>>,
    pub(super) median: Option<f64>,
    pub(super) width: Option<f64>,
    pub(super) min: Option<f64>,
    pub(super) max: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawIntruder {
    pub(super) diameter: f64,
    pub(super) at: Option<String>,
    pub(super) height: Option<f64>,
    pub(super) x: Option<f64>,
    pub(super) y: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawInitial {
    pub(super) kind: String,
    pub(super) path: Option<String>,
    pub(super) cycle: Option<i64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawStage {
    pub(super) name: Option<String>,
    /// A number, a list, or a range table (`super::schedule`).
    pub(super) eps: toml::Value,
    pub(super) ramp: Option<String>,
    pub(super) cycles: i64,
    pub(super) d: Option<f64>,
    pub(super) e: Option<f64>,
    pub(super) batch: Option<i64>,
    pub(super) lateral: Option<bool>,
    pub(super) monte_carlo: Option<bool>,
    pub(super) stabilization: Option<String>,
    pub(super) mc: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawOutput {
    pub(super) store_every: Option<i64>,
    pub(super) store_pairs: Option<bool>,
}

/// The tables of a scene file and the keys each accepts, read from the
/// parser's own structs (the names serde asks for), so that docs/scenes.md
/// can be held to them.
pub fn accepted_keys() -> Vec<(&'static str, &'static [&'static str])> {
    vec![
        ("", fields_of::<RawScene>()),
        ("system", fields_of::<RawSystem>()),
        ("system.sizes", fields_of::<RawSizes>()),
        ("system.intruder", fields_of::<RawIntruder>()),
        ("system.container", fields_of::<RawContainer>()),
        ("initial", fields_of::<RawInitial>()),
        ("stage", fields_of::<RawStage>()),
        ("output", fields_of::<RawOutput>()),
    ]
}

/// The field names a derived `Deserialize` passes to `deserialize_struct`.
fn fields_of<T: for<'de> Deserialize<'de>>() -> &'static [&'static str] {
    let mut fields: &'static [&'static str] = &[];
    // It fails by design once it has the names: nothing is deserialized.
    let _ = T::deserialize(FieldsOf(&mut fields));
    fields
}

/// A deserializer that only records the fields a struct asks for.
struct FieldsOf<'a>(&'a mut &'static [&'static str]);

impl<'de> serde::Deserializer<'de> for FieldsOf<'_> {
    type Error = serde::de::value::Error;

    fn deserialize_any<V: serde::de::Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
        Err(serde::de::Error::custom("not a struct"))
    }

    fn deserialize_struct<V: serde::de::Visitor<'de>>(
        self,
        _: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Self::Error> {
        *self.0 = fields;
        Err(serde::de::Error::custom("fields read"))
    }

    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf option unit unit_struct newtype_struct seq tuple
        tuple_struct map enum identifier ignored_any
    }
}

/// The scene text as TOML, or one line naming the file, the key (where the
/// line says which) and the line.
pub(super) fn read(text: &str, path: &Path) -> Result<RawScene> {
    toml::from_str(text).map_err(|e| {
        let at = e
            .span()
            .map(|s| format!(" (line {})", line_of(text, s.start)))
            .unwrap_or_default();
        let key = e
            .span()
            .and_then(|s| key_at(text, s.start))
            .map(|k| format!("{k}: "))
            .unwrap_or_default();
        anyhow!(
            "{}: {key}{}{at}",
            path.display(),
            crate::store::one_line(e.message().trim())
        )
    })
}

/// The 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// The key a TOML error at byte `offset` of `text` is about, as the scene
/// names keys (`system.n`, `stage[1].eps`): the key of the line it falls
/// on, under the last table header above it. None when the line holds no
/// `key =` (an error in the syntax itself).
fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |k| k + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let (key, _) = line.split_once('=')?;
    let key = key.trim();
    // Only a bare or dotted key on its own line: inside an inline table
    // (`system = { n = ... }`) or past a quoted key the line does not say
    // which key it is, and no key is better than a wrong one.
    let bare = |k: &str| {
        !k.is_empty()
            && k.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
    };
    if !bare(key) || line[..line.len().min(offset - line_start)].contains('{') {
        return None;
    }
    let mut table = String::new();
    let mut stages = 0usize;
    for l in text[..line_start].lines().map(str::trim) {
        if let Some(h) = l.strip_prefix("[[").and_then(|h| h.split("]]").next()) {
            let h = h.trim().trim_matches('"');
            if h == "stage" {
                stages += 1;
                table = format!("stage[{}]", stages - 1);
            } else {
                table = h.to_string();
            }
        } else if let Some(h) = l.strip_prefix('[').and_then(|h| h.split(']').next()) {
            table = h.trim().trim_matches('"').to_string();
        }
    }
    Some(if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    })
}
