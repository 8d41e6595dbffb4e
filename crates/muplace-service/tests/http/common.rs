//! Fixtures shared by the tests of this binary (the HTTP client and the server under test are in `client`): the
//! paper's example specs, a long job, the CLI's evaluation of a spec, and the report keys as the OpenAPI document
//! lists them.

/// The paper's example specs.
pub const SHOULDER: &str = include_str!("../../../../examples/shoulder.toml");
pub const EXAMPLES: [(&str, &str); 8] = [
    ("shoulder", SHOULDER),
    ("A1", include_str!("../../../../examples/A1.toml")),
    ("A2", include_str!("../../../../examples/A2.toml")),
    ("B1", include_str!("../../../../examples/B1.toml")),
    ("B2", include_str!("../../../../examples/B2.toml")),
    ("C", include_str!("../../../../examples/C.toml")),
    ("D1", include_str!("../../../../examples/D1.toml")),
    ("D2", include_str!("../../../../examples/D2.toml")),
];

/// The examples that have a `[placement]` (C is for the optimiser only).
pub fn evaluable() -> Vec<(&'static str, &'static str)> {
    EXAMPLES.into_iter().filter(|(name, _)| *name != "C").collect()
}

/// Where to post [`LONG_SPEC`]: the largest budget.
pub const LONG_JOB: &str = "/v1/optimise?budget=10000000";

/// A spec whose optimisation certainly outlasts every test that stops it (the repository's
/// `tests/fixtures/long-optimisation.toml`: the shoulder scored and explored at 0.6 mm, about 40 s of search on
/// two cores).
pub const LONG_SPEC: &str = include_str!("../../../../tests/fixtures/long-optimisation.toml");

/// The `evaluate --json` text of `toml`, computed in this process by muplace-spec as the CLI does it.
pub fn expected_evaluation(toml: &str, o: &muplace_spec::EvaluateOverrides) -> String {
    let spec = muplace_spec::Spec::from_toml(toml, "expected.toml", ".".as_ref()).unwrap();
    let mut text = serde_json::to_string_pretty(&spec.evaluate(o).unwrap()).unwrap();
    text.push('\n');
    text
}

/// The keys of the report object `schema` (e.g. `"Evaluation"`) in the order of the OpenAPI document: the one list
/// of a report's keys that the CLI, HTTP and Python tests check against.
pub fn report_keys(schema: &str) -> Vec<String> {
    let document: serde_json::Value = serde_json::from_str(muplace_service::OPENAPI_JSON).unwrap();
    let properties = document["components"]["schemas"][schema]["properties"].as_object();
    properties.unwrap_or_else(|| panic!("the OpenAPI document has no schema {schema}")).keys().cloned().collect()
}
