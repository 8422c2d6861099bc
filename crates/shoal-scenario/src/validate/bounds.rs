//! The numeric range of every key, read once from the formats' JSON Schemas: the bounds are
//! declared beside the fields in `raw.rs` (`#[schemars(range(..))]`), so the schema documents
//! exactly what validation enforces.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use serde_json::Value;

/// Inclusive `[min, max]` per key path, array indices written `[]` (`vehicles[].position-m[]`).
#[derive(Debug, Default)]
pub struct Bounds(BTreeMap<String, Range>);

/// One numeric key's range; `None` where the schema gives no bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// `minimum`.
    pub min: Option<f64>,
    /// `maximum`.
    pub max: Option<f64>,
}

/// The key path with every `[N]` written `[]`: `vehicles[2].position-m` → `vehicles[].position-m`.
fn normalise(key: &str) -> String {
    let mut out = String::with_capacity(key.len());
    let mut in_index = false;
    for ch in key.chars() {
        match ch {
            '[' => {
                in_index = true;
                out.push('[');
            }
            ']' => {
                in_index = false;
                out.push(']');
            }
            _ if in_index => {}
            _ => out.push(ch),
        }
    }
    out
}

impl Bounds {
    /// Every numeric leaf of `schema` (a schemars root with `$defs`).
    pub fn from_schema(schema: &Value) -> Self {
        let mut b = Bounds::default();
        walk(schema, schema, "", &mut b.0, 0);
        b
    }

    /// The scenario format's bounds.
    pub fn scenario() -> &'static Bounds {
        static B: OnceLock<Bounds> = OnceLock::new();
        B.get_or_init(|| Bounds::from_schema(&crate::json_schema()))
    }

    /// The vehicle-model format's bounds.
    pub fn model() -> &'static Bounds {
        static B: OnceLock<Bounds> = OnceLock::new();
        B.get_or_init(|| Bounds::from_schema(&crate::model_json_schema()))
    }

    /// The schema path of a key: every `[N]` written `[]`.
    pub fn pattern(key: &str) -> String {
        normalise(key)
    }

    /// The range of `key` (indices allowed: they are normalised).
    pub fn get(&self, key: &str) -> Option<Range> {
        self.0.get(&normalise(key)).copied()
    }

    /// Every numeric key with its range, in path order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, Range)> {
        self.0.iter().map(|(k, r)| (k.as_str(), *r))
    }
}

fn resolve<'a>(root: &'a Value, node: &'a Value) -> &'a Value {
    match node.get("$ref").and_then(Value::as_str).and_then(|r| r.strip_prefix("#/")) {
        Some(ptr) => root.pointer(&format!("/{ptr}")).unwrap_or(node),
        None => node,
    }
}

fn has_type(node: &Value, t: &str) -> bool {
    match node.get("type") {
        Some(Value::String(s)) => s == t,
        Some(Value::Array(a)) => a.iter().any(|x| x.as_str() == Some(t)),
        _ => false,
    }
}

fn walk(root: &Value, node: &Value, path: &str, out: &mut BTreeMap<String, Range>, depth: usize) {
    if depth > 32 {
        return;
    }
    let node = resolve(root, node);
    for alt in ["anyOf", "oneOf", "allOf"] {
        for v in node.get(alt).and_then(Value::as_array).into_iter().flatten() {
            walk(root, v, path, out, depth + 1);
        }
    }
    if let Some(props) = node.get("properties").and_then(Value::as_object) {
        for (name, sub) in props {
            let p = if path.is_empty() { name.clone() } else { format!("{path}.{name}") };
            walk(root, sub, &p, out, depth + 1);
        }
    }
    if let Some(items) = node.get("items").filter(|i| i.is_object() && has_type(node, "array")) {
        walk(root, items, &format!("{path}[]"), out, depth + 1);
    }
    if has_type(node, "number") || has_type(node, "integer") {
        let range = Range {
            min: node.get("minimum").and_then(Value::as_f64),
            max: node.get("maximum").and_then(Value::as_f64),
        };
        out.entry(path.to_string()).or_insert(range);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_are_normalised() {
        assert_eq!(normalise("vehicles[12].position-m"), "vehicles[].position-m");
        assert_eq!(normalise("hull.half-extents-m[1]"), "hull.half-extents-m[]");
        assert_eq!(normalise("law.w-p"), "law.w-p");
    }

    #[test]
    fn every_numeric_key_of_both_formats_has_a_minimum_and_a_maximum() {
        for (what, b) in [("scenario", Bounds::scenario()), ("model", Bounds::model())] {
            let open: Vec<_> = b.iter().filter(|(_, r)| r.min.is_none() || r.max.is_none()).collect();
            assert!(open.is_empty(), "{what} keys without both bounds: {open:?}");
            assert!(b.iter().count() > 20, "{what}: only {} numeric keys found", b.iter().count());
        }
        let s = Bounds::scenario();
        assert_eq!(s.get("law.w-p"), Some(Range { min: Some(1e-3), max: Some(1e3) }));
        assert!(s.get("vehicles[3].position-m[]").is_some());
        assert!(s.get("graph.k").is_some(), "a key inside a tagged enum variant");
        assert!(Bounds::model().get("hull.radius-m").is_some());
        assert!(Bounds::model().get("thrusters[0].max-forward-n").is_some());
    }
}
