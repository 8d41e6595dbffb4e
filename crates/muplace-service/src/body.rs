//! Spec bodies: TOML or JSON text to a validated [`Spec`], with the service's own refusals (files, sample cap)
//! and the query-string overrides of the CLI's flags.

use std::collections::HashMap;
use std::path::Path;
use std::str::FromStr;
use std::sync::Arc;

use axum::http::{HeaderMap, StatusCode, header};
use muplace_core::ManipulabilityIndex;
use muplace_geometry::{SampleCaps, Unreachable};
use muplace_spec::options::{self, Setting};
use muplace_spec::{EvaluateOverrides, OptimiseOverrides, Spec, SpecError};

use crate::error::ApiError;

/// The folder that relative paths of a spec would be resolved against. It is never read: parts that name files
/// are refused before the spec is built.
const NO_BASE: &str = "/nonexistent/muplace-service";

/// The format of a spec body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Toml,
    Json,
}

impl Format {
    /// The file name that messages give the body.
    fn file_name(self) -> &'static str {
        match self {
            Self::Toml => "request.toml",
            Self::Json => "request.json",
        }
    }
}

/// The body's format from its `Content-Type` (`application/toml`, `application/json`, their `x-`/`+`
/// variants, `text/plain`), or sniffed from the text (JSON when it starts with `{`) when there is none or it is
/// curl's default `application/x-www-form-urlencoded` or `application/octet-stream`.
pub fn format_of(headers: &HeaderMap, text: &str) -> Result<Format, ApiError> {
    let Some(value) = headers.get(header::CONTENT_TYPE) else {
        return Ok(if text.trim_start().starts_with('{') { Format::Json } else { Format::Toml });
    };
    let value = value.to_str().unwrap_or("").to_ascii_lowercase();
    let mime = value.split(';').next().unwrap_or("").trim();
    match mime {
        "application/toml" | "application/x-toml" | "text/toml" | "text/x-toml" | "text/plain" => Ok(Format::Toml),
        m if m == "application/json" || m.ends_with("+json") || m == "text/json" => Ok(Format::Json),
        // No type, or curl's default for `--data-binary` (and a generic binary type): look at the text.
        "" | "application/x-www-form-urlencoded" | "application/octet-stream" => {
            Ok(if text.trim_start().starts_with('{') { Format::Json } else { Format::Toml })
        }
        other => Err(ApiError::new(
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "unsupported_media_type",
            format!(
                "a spec body is TOML (Content-Type: application/toml) or the same structure as JSON \
                 (Content-Type: application/json), not `{other}`"
            ),
        )),
    }
}

/// The spec's TOML text: the body itself, or the JSON body converted to TOML of the same structure.
pub fn toml_text(format: Format, bytes: &[u8]) -> Result<String, ApiError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        ApiError::bad_request(format!(
            "the body is not UTF-8 text (byte {}); a spec is TOML or JSON text",
            e.valid_up_to()
        ))
    })?;
    match format {
        Format::Toml => Ok(text.to_owned()),
        Format::Json => {
            let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
                ApiError::new(
                    StatusCode::BAD_REQUEST,
                    "bad_json",
                    format!("request.json:{}:{}: the body is not valid JSON: {e}", e.line(), e.column()),
                )
            })?;
            if !value.is_object() {
                return Err(ApiError::new(
                    StatusCode::BAD_REQUEST,
                    "bad_json",
                    "request.json: a JSON spec is an object with the structure of the TOML spec, e.g. \
                     {\"part\": [{\"shape\": \"box\", \"size\": [100, 100, 100]}], \"placement\": {\"position\": [0, 0, 150]}}",
                ));
            }
            if let Some(path) = find_null(&value, String::new()) {
                return Err(ApiError::new(
                    StatusCode::BAD_REQUEST,
                    "bad_spec",
                    format!("request.json: `{path}` is null; TOML has no null: leave the key out instead"),
                ));
            }
            toml::to_string(&value).map_err(|e| {
                ApiError::new(
                    StatusCode::BAD_REQUEST,
                    "bad_spec",
                    format!("request.json: the JSON has no TOML equivalent: {e}"),
                )
            })
        }
    }
}

/// The dotted path of the first `null` in `value`.
fn find_null(value: &serde_json::Value, at: String) -> Option<String> {
    match value {
        serde_json::Value::Null => Some(if at.is_empty() { "(the body)".to_owned() } else { at }),
        serde_json::Value::Array(a) => a.iter().enumerate().find_map(|(i, v)| find_null(v, format!("{at}[{}]", i + 1))),
        serde_json::Value::Object(o) => o.iter().find_map(|(k, v)| {
            let key = if at.is_empty() { k.clone() } else { format!("{at}.{k}") };
            find_null(v, key)
        }),
        _ => None,
    }
}

/// Refuse specs that name a file on the server (`mesh` and `trajectory` parts, a serial device's `urdf`; found by
/// [`muplace_spec::file_references`]), located like the CLI's errors.
fn refuse_files(text: &str, file: &str) -> Result<(), ApiError> {
    match muplace_spec::file_references(text, file).first() {
        None => Ok(()),
        Some(reference) => {
            let e = reference.refusal(
                text,
                "the service does not read files on the server for a network client (the CLI, `muplace evaluate \
                 SPEC`, reads them)",
            );
            Err(ApiError::new(StatusCode::BAD_REQUEST, "file_not_allowed", e.to_string()))
        }
    }
}

/// Parse and validate a spec body (CPU work: call it off the async runtime).
pub fn parse_spec(format: Format, bytes: &[u8]) -> Result<Spec, ApiError> {
    let text = toml_text(format, bytes)?;
    let file = format.file_name();
    refuse_files(&text, file)?;
    Spec::from_toml(&text, file, Path::new(NO_BASE)).map_err(ApiError::from)
}

/// The sampling caps of a service that allows `max_samples` samples: that many samples, and 8 grid cells per
/// sample (the grid scan costs too: a sphere fills half its box, a thin shell far less). Every sampling of a
/// request's spec stays under them, and the spec is checked against them before it runs
/// ([`Spec::check_sampling`]).
pub fn sample_caps(max_samples: u64) -> SampleCaps {
    SampleCaps { samples: max_samples, grid_cells: max_samples.saturating_mul(8) }
}

/// The query-string overrides: `resolution`, `index`, `unreachable` (both endpoints), `seed`, `budget`
/// (optimise only) — the CLI's flags.
pub struct Overrides {
    pub evaluate: EvaluateOverrides,
    pub seed: Option<u64>,
    pub budget: Option<u64>,
}

/// A query parameter checked by its option's one function in `muplace_spec::options`: a refusal is a 400 that
/// names the parameter, in the words of the spec key and the CLI flag.
fn query_value<T: FromStr, U>(
    setting: Setting,
    value: &str,
    check: fn(T) -> Result<U, SpecError>,
) -> Result<U, ApiError> {
    options::parse(setting, value, check).map_err(|e| ApiError::bad_request(format!("query parameter {e}")))
}

/// Read the overrides from the query; `optimise` allows `seed` and `budget` too. Unknown keys are refused.
pub fn overrides(query: &HashMap<String, String>, optimise: bool) -> Result<Overrides, ApiError> {
    let mut o = Overrides { evaluate: EvaluateOverrides::default(), seed: None, budget: None };
    let mut keys: Vec<&String> = query.keys().collect();
    keys.sort();
    for key in keys {
        let value = &query[key];
        match key.as_str() {
            "resolution" => {
                o.evaluate.resolution_mm = Some(query_value(Setting::Resolution, value, options::resolution_mm)?);
            }
            "index" => {
                let index = ManipulabilityIndex::from_str(value.trim())
                    .map_err(|e| ApiError::bad_request(format!("query parameter `index`: {e}")))?;
                o.evaluate.index = Some(index);
            }
            "unreachable" => {
                let policy = Unreachable::from_str(value.trim())
                    .map_err(|e| ApiError::bad_request(format!("query parameter `unreachable`: {e}")))?;
                o.evaluate.unreachable = Some(policy);
            }
            "seed" if optimise => o.seed = Some(query_value(Setting::Seed, value, options::seed)?),
            "budget" if optimise => o.budget = Some(query_value(Setting::Budget, value, options::budget)?),
            other => {
                let allowed = if optimise {
                    "resolution, index, unreachable, seed, budget"
                } else {
                    "resolution, index, unreachable"
                };
                return Err(ApiError::bad_request(format!(
                    "unknown query parameter `{other}`; this endpoint takes {allowed}"
                )));
            }
        }
    }
    Ok(o)
}

impl Overrides {
    /// The optimiser's overrides with `cancel`.
    pub fn optimise(&self, cancel: Arc<std::sync::atomic::AtomicBool>) -> OptimiseOverrides {
        OptimiseOverrides { evaluate: self.evaluate, seed: self.seed, budget: self.budget, cancel: Some(cancel) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesh_parts_are_refused_with_a_location() {
        let text =
            "[[part]]\nshape = \"box\"\nsize = [1.0, 1.0, 1.0]\n[[part]]\nshape = \"mesh\"\npath = \"/etc/passwd\"\n";
        let e = parse_spec(Format::Toml, text.as_bytes()).err().map(|e| e.body);
        let e = e.unwrap_or_else(|| unreachable!("a mesh part must be refused"));
        assert_eq!(e.error, "file_not_allowed");
        assert!(e.detail.starts_with("request.toml:5:9: `part[2].shape`"), "{}", e.detail);
    }

    #[test]
    fn urdf_devices_are_refused_with_a_location() {
        let text =
            "[device]\nfamily = \"serial\"\nurdf = \"/etc/passwd\"\n[[part]]\nshape = \"sphere\"\nradius = 3.0\n";
        let e = parse_spec(Format::Toml, text.as_bytes()).err().map(|e| e.body);
        let e = e.unwrap_or_else(|| unreachable!("a URDF path must be refused"));
        assert_eq!(e.error, "file_not_allowed");
        assert!(e.detail.starts_with("request.toml:3:8: `device.urdf`"), "{}", e.detail);
    }

    #[test]
    fn files_of_several_devices_and_of_obstacles_are_refused_with_a_location() {
        let device = "[[device]]\nname = \"a\"\nmodel = \"phantom-omni\"\n[device.mount]\nposition = [0.0, 0.0, 0.0]\n";
        let serial = "[[device]]\nname = \"b\"\nfamily = \"serial\"\nurdf = \"/etc/passwd\"\n";
        let part = "[[part]]\nshape = \"sphere\"\nradius = 3.0\n";
        let text = format!("{device}{serial}{part}");
        let e = parse_spec(Format::Toml, text.as_bytes()).err().map(|e| e.body);
        let e = e.unwrap_or_else(|| unreachable!("a URDF path must be refused"));
        assert!(e.detail.starts_with("request.toml:9:8: `device[2].urdf`"), "{}", e.detail);
        let text = format!("{device}{part}[[obstacle]]\nshape = \"mesh\"\npath = \"/etc/passwd\"\n");
        let e = parse_spec(Format::Toml, text.as_bytes()).err().map(|e| e.body);
        let e = e.unwrap_or_else(|| unreachable!("a mesh obstacle must be refused"));
        assert!(e.detail.contains("`obstacle[1].shape`"), "{}", e.detail);
    }

    #[test]
    fn json_converts_to_the_same_spec() {
        let json = r#"{"part": [{"shape": "box", "size": [100, 100, 100.0]}], "placement": {"position": [-10, 94, 151],
            "rotate": [{"axis": "z", "deg": 45}]}}"#;
        let toml = "[[part]]\nshape = \"box\"\nsize = [100.0, 100.0, 100.0]\n[placement]\nposition = [-10.0, 94.0, 151.0]\n\
                    rotate = [{ axis = \"z\", deg = 45.0 }]\n";
        // The same spec: the same evaluation as the TOML of that structure, number for number.
        let coarse = EvaluateOverrides { resolution_mm: Some(10.0), ..EvaluateOverrides::default() };
        let evaluate = |format, text: &str| {
            let spec = parse_spec(format, text.as_bytes()).map_err(|e| e.body.detail).unwrap();
            serde_json::to_string(&spec.evaluate(&coarse).unwrap()).unwrap()
        };
        assert_eq!(evaluate(Format::Json, json), evaluate(Format::Toml, toml));
    }

    #[test]
    fn the_sample_check_is_the_samplers_under_the_services_caps() {
        let mut text = String::new();
        for _ in 0..20 {
            text.push_str("[[part]]\nshape = \"sphere\"\nradius = 60.0\n");
        }
        let mut spec = parse_spec(Format::Toml, text.as_bytes()).map_err(|e| e.body.detail).unwrap();
        // 60 cells a side; the spheres' summed volume (20 × 113 097 cells) is capped at the grid.
        spec.sample_caps = sample_caps(216_000);
        let estimate = spec.check_sampling(2.0).unwrap();
        assert_eq!(estimate.samples.to_bits(), 216_000.0_f64.to_bits());
        assert!(spec.sample(2.0).unwrap().len() as f64 <= estimate.samples);
        spec.sample_caps = sample_caps(215_999);
        let refused = ApiError::from(spec.check_sampling(2.0).unwrap_err()).body;
        assert_eq!(refused.error, "too_many_samples");
        assert!(
            refused.detail.contains("about 216000 samples, more than this service's cap of 215999"),
            "{}",
            refused.detail
        );
        // The run itself stays under the caps too.
        assert_eq!(ApiError::from(spec.sample(2.0).unwrap_err()).body.error, "too_many_samples");
        assert_eq!(ApiError::from(spec.check_sampling(f64::NAN).unwrap_err()).body.error, "bad_spec");
    }

    #[test]
    fn json_null_is_named() {
        let e = parse_spec(Format::Json, br#"{"part": [{"shape": "box", "size": null}]}"#).err().map(|e| e.body.detail);
        assert_eq!(
            e.as_deref(),
            Some("request.json: `part[1].size` is null; TOML has no null: leave the key out instead")
        );
    }
}
