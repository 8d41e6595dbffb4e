//! `GET /v1/devices`: the object of `muplace devices --json`.

use muplace_spec::device_listing;

/// `{devices: [..]}` exactly as `muplace devices --json` prints it, pretty, with the final newline.
pub fn devices_text() -> String {
    let mut text = serde_json::to_string_pretty(&device_listing()).unwrap_or_else(|_| "{}".to_owned());
    text.push('\n');
    text
}
