//! Checks JSON values against the schemas of the server's OpenAPI document (`/api/openapi.json`): types,
//! required and documented properties, arrays, enums, `$ref`, `allOf`, `oneOf`. Stricter than JSON Schema
//! in one way: an object whose schema lists properties may carry no others, so a field added to a response
//! without its schema fails.

use serde_json::Value;

/// The schema of the JSON answer `status` of operation `method path` (`path` as the document writes it, e.g.
/// `/api/robots/{name}`), or an error saying what the document lacks.
pub fn response_schema<'d>(doc: &'d Value, method: &str, path: &str, status: u16) -> Result<&'d Value, String> {
    let op = doc["paths"]
        .get(path)
        .and_then(|p| p.get(method.to_ascii_lowercase()))
        .ok_or_else(|| format!("the document has no operation {method} {path}"))?;
    let response = op["responses"]
        .get(status.to_string())
        .ok_or_else(|| format!("{method} {path} documents no {status} response"))?;
    response["content"]
        .get("application/json")
        .and_then(|c| c.get("schema"))
        .ok_or_else(|| format!("{method} {path} documents its {status} response without a JSON schema"))
}

/// The named schema of the document's components.
pub fn component<'d>(doc: &'d Value, name: &str) -> &'d Value {
    doc["components"]["schemas"].get(name).unwrap_or_else(|| panic!("no component schema {name}"))
}

/// Every way `value` breaks `schema`, each with the JSON path where (empty: it matches).
pub fn violations(doc: &Value, schema: &Value, value: &Value) -> Vec<String> {
    let mut out = Vec::new();
    check(doc, schema, value, "$", &mut out);
    out
}

/// Panics with the violations when `value` breaks `schema`.
pub fn assert_matches(doc: &Value, schema: &Value, value: &Value, what: &str) {
    let v = violations(doc, schema, value);
    assert!(v.is_empty(), "{what} does not match its schema:\n  {}\nvalue: {}", v.join("\n  "), abbreviated(value));
}

fn abbreviated(value: &Value) -> String {
    let text = value.to_string();
    match text.char_indices().nth(2000) {
        Some((cut, _)) => format!("{}…", &text[..cut]),
        None => text,
    }
}

fn resolve<'d>(doc: &'d Value, schema: &'d Value) -> &'d Value {
    match schema.get("$ref").and_then(Value::as_str) {
        Some(r) => {
            let name = r.strip_prefix("#/components/schemas/").unwrap_or_else(|| panic!("unsupported $ref {r}"));
            resolve(doc, component(doc, name))
        }
        None => schema,
    }
}

/// The properties an object schema documents, through `allOf`; `None` when it allows any (a free-form part).
fn documented_properties(doc: &Value, schema: &Value, out: &mut Vec<String>) -> bool {
    let schema = resolve(doc, schema);
    if let Some(parts) = schema.get("allOf").and_then(Value::as_array) {
        return parts.iter().all(|p| documented_properties(doc, p, out));
    }
    if schema.get("oneOf").is_some() || schema.get("anyOf").is_some() {
        return false;
    }
    match schema.get("properties").and_then(Value::as_object) {
        Some(props) => {
            out.extend(props.keys().cloned());
            schema.get("additionalProperties").is_none_or(|a| a == &Value::Bool(false))
        }
        None => false,
    }
}

fn type_matches(t: &str, value: &Value) -> bool {
    match t {
        "null" => value.is_null(),
        "boolean" => value.is_boolean(),
        "integer" => value.is_i64() || value.is_u64(),
        "number" => value.is_number(),
        "string" => value.is_string(),
        "array" => value.is_array(),
        "object" => value.is_object(),
        other => panic!("unknown schema type {other}"),
    }
}

fn check(doc: &Value, schema: &Value, value: &Value, at: &str, out: &mut Vec<String>) {
    let schema = resolve(doc, schema);
    if let Some(parts) = schema.get("allOf").and_then(Value::as_array) {
        for part in parts {
            check_shallow(doc, part, value, at, out);
        }
        // Properties documented by no part.
        let mut names = Vec::new();
        if value.is_object() && documented_properties(doc, schema, &mut names) {
            for key in value.as_object().into_iter().flat_map(|o| o.keys()) {
                if !names.contains(key) {
                    out.push(format!("{at}.{key}: not documented"));
                }
            }
        }
        return;
    }
    check_shallow(doc, schema, value, at, out);
    let mut names = Vec::new();
    if value.is_object() && schema.get("properties").is_some() && documented_properties(doc, schema, &mut names) {
        for key in value.as_object().into_iter().flat_map(|o| o.keys()) {
            if !names.contains(key) {
                out.push(format!("{at}.{key}: not documented"));
            }
        }
    }
}

/// Everything but the "no undocumented properties" rule (which `check` applies to the whole `allOf`).
fn check_shallow(doc: &Value, schema: &Value, value: &Value, at: &str, out: &mut Vec<String>) {
    let schema = resolve(doc, schema);
    if let Some(parts) = schema.get("allOf").and_then(Value::as_array) {
        for part in parts {
            check_shallow(doc, part, value, at, out);
        }
    }
    for key in ["oneOf", "anyOf"] {
        if let Some(options) = schema.get(key).and_then(Value::as_array) {
            let fits = options.iter().filter(|o| violations_at(doc, o, value, at).is_empty()).count();
            let ok = if key == "oneOf" { fits == 1 } else { fits >= 1 };
            if !ok {
                let why: Vec<String> = options.iter().flat_map(|o| violations_at(doc, o, value, at)).collect();
                out.push(format!("{at}: fits {fits} of the {} {key} options ({})", options.len(), why.join("; ")));
            }
        }
    }
    if let Some(t) = schema.get("type") {
        let types: Vec<&str> = match t {
            Value::String(s) => vec![s.as_str()],
            Value::Array(a) => a.iter().filter_map(Value::as_str).collect(),
            other => panic!("bad type {other}"),
        };
        if !types.iter().any(|t| type_matches(t, value)) {
            out.push(format!("{at}: {} is not of type {}", abbreviated(value), types.join(" | ")));
            return;
        }
    }
    if let Some(options) = schema.get("enum").and_then(Value::as_array)
        && !options.contains(value)
    {
        out.push(format!("{at}: {value} is none of {}", Value::Array(options.clone())));
    }
    if let (Some(min), Some(x)) = (schema.get("minimum").and_then(Value::as_f64), value.as_f64())
        && x < min
    {
        out.push(format!("{at}: {x} is below the minimum {min}"));
    }
    if let Some(object) = value.as_object() {
        for name in schema.get("required").and_then(Value::as_array).into_iter().flatten().filter_map(Value::as_str) {
            if !object.contains_key(name) {
                out.push(format!("{at}: lacks the required property {name}"));
            }
        }
        let props = schema.get("properties").and_then(Value::as_object);
        for (key, v) in object {
            match props.and_then(|p| p.get(key)) {
                Some(s) => check(doc, s, v, &format!("{at}.{key}"), out),
                None => {
                    if let Some(extra) = schema.get("additionalProperties").filter(|a| a.is_object()) {
                        check(doc, extra, v, &format!("{at}.{key}"), out);
                    }
                }
            }
        }
    }
    if let Some(items) = value.as_array() {
        if let Some(s) = schema.get("items") {
            for (i, v) in items.iter().enumerate() {
                check(doc, s, v, &format!("{at}[{i}]"), out);
            }
        }
        let len = items.len() as u64;
        if schema.get("minItems").and_then(Value::as_u64).is_some_and(|m| len < m)
            || schema.get("maxItems").and_then(Value::as_u64).is_some_and(|m| len > m)
        {
            out.push(format!("{at}: {len} items, outside the schema's minItems/maxItems"));
        }
    }
}

fn violations_at(doc: &Value, schema: &Value, value: &Value, at: &str) -> Vec<String> {
    let mut out = Vec::new();
    check(doc, schema, value, at, &mut out);
    out
}
