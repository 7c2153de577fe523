//! The JSON schemas the logger embeds, and the lint that keeps them importable by Foxglove.
//!
//! Foxglove turns a channel's `jsonschema` into the datatypes of its panels and drops a
//! topic whose schema it cannot import. Its importer takes one `type` per field (no type
//! unions such as `["number", "null"]`), needs `properties` on every object and `items` on
//! every array, and accepts `oneOf` only as a list of numeric `const` alternatives (enums).
//! [`lint`] finds each of these; the `foxglove.*` schemas are Foxglove's own, vendored
//! unchanged from `@foxglove/schemas` (see `foxglove/LICENSE`).

use serde_json::Value;

/// `foxglove.SceneUpdate`, as `@foxglove/schemas` ships it.
pub const SCENE_UPDATE: &str = include_str!("foxglove/SceneUpdate.json");
/// `foxglove.FrameTransforms`, as `@foxglove/schemas` ships it.
pub const FRAME_TRANSFORMS: &str = include_str!("foxglove/FrameTransforms.json");

/// Parses one of the vendored schemas.
pub fn vendored(text: &str) -> Value {
    // The vendored files are JSON (checked by the unit test below); a broken one would be a
    // build defect, logged as an empty schema that the lint and the checker then reject.
    serde_json::from_str(text).unwrap_or(Value::Null)
}

/// The constructs of `schema` that Foxglove's importer rejects, one line each, with the
/// JSON path where they are (`$` is the root).
pub fn lint(schema: &Value) -> Vec<String> {
    let mut out = Vec::new();
    walk(schema, "$", &mut out);
    out
}

fn walk(s: &Value, at: &str, out: &mut Vec<String>) {
    let Some(obj) = s.as_object() else {
        out.push(format!("{at}: a schema must be an object"));
        return;
    };
    if let Some(alternatives) = obj.get("oneOf") {
        let enum_like = alternatives.as_array().is_some_and(|a| {
            a.iter()
                .all(|x| x.get("const").is_some_and(Value::is_number))
        });
        if !enum_like {
            out.push(format!(
                "{at}: `oneOf` other than numeric `const` alternatives"
            ));
        }
        return;
    }
    for k in ["anyOf", "allOf", "$ref", "not", "if"] {
        if obj.contains_key(k) {
            out.push(format!("{at}: `{k}` is not imported"));
        }
    }
    match obj.get("type") {
        Some(Value::String(t)) => match t.as_str() {
            "object" => match obj.get("properties").and_then(Value::as_object) {
                Some(props) => {
                    for (name, p) in props {
                        walk(p, &format!("{at}.{name}"), out);
                    }
                }
                None => out.push(format!("{at}: an object without `properties`")),
            },
            "array" => match obj.get("items") {
                Some(items) => walk(items, &format!("{at}[]"), out),
                None => out.push(format!("{at}: an array without `items`")),
            },
            "number" | "integer" | "string" | "boolean" => {}
            other => out.push(format!("{at}: unsupported type `{other}`")),
        },
        Some(t @ Value::Array(_)) => out.push(format!("{at}: a type union {t}")),
        Some(t) => out.push(format!("{at}: `type` {t} is not a type name")),
        None => out.push(format!("{at}: no `type`")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::logger::embedded_schemas;
    use serde_json::json;

    #[test]
    fn every_schema_the_logger_embeds_is_importable() {
        let schemas = embedded_schemas();
        assert_eq!(schemas.len(), 7);
        for (name, schema) in schemas {
            assert!(schema.is_object(), "{name} does not parse");
            let found = lint(&schema);
            assert!(found.is_empty(), "{name}: {found:#?}");
        }
    }

    #[test]
    fn the_vendored_schemas_are_foxgloves() {
        let scene = vendored(SCENE_UPDATE);
        assert_eq!(scene["title"], "foxglove.SceneUpdate");
        assert_eq!(
            vendored(FRAME_TRANSFORMS)["title"],
            "foxglove.FrameTransforms"
        );
    }

    #[test]
    fn the_lint_finds_unions_bare_objects_and_bare_arrays() {
        let bad = json!({"type": "object", "properties": {
            "a": {"type": ["number", "null"]},
            "b": {"type": "array", "items": {"type": ["number", "null"]}},
            "c": {"type": "object"},
            "d": {"type": "array"},
            "e": {"type": "array", "items": {"type": "object"}},
            "f": {"oneOf": [{"type": "string"}]},
            "g": {"type": "null"},
            "ok": {"oneOf": [{"const": 0, "title": "A"}, {"const": 1, "title": "B"}]}
        }});
        let found = lint(&bad);
        assert_eq!(
            found,
            [
                "$.a: a type union [\"number\",\"null\"]",
                "$.b[]: a type union [\"number\",\"null\"]",
                "$.c: an object without `properties`",
                "$.d: an array without `items`",
                "$.e[]: an object without `properties`",
                "$.f: `oneOf` other than numeric `const` alternatives",
                "$.g: unsupported type `null`",
            ]
        );
    }
}
