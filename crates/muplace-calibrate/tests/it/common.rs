//! Helpers shared by the family tests of this binary: the options that fit a list of keys, a fit that must
//! succeed, and the key groups of a rank deficiency.

use muplace_calibrate::{Calibration, CalibrationError, CalibrationOptions};

/// The options that fit exactly the keys of `list`.
pub fn keys(list: &[&str]) -> CalibrationOptions {
    CalibrationOptions { fit: Some(list.iter().map(|s| (*s).to_owned()).collect()), ..Default::default() }
}

/// The calibration of a fit that must succeed.
pub fn ok(result: Result<Calibration, CalibrationError>) -> Calibration {
    result.unwrap_or_else(|e| panic!("fit failed: {e}"))
}

/// The message and the key groups (each sorted) of a rank deficiency; anything else fails the test.
pub fn rank_keys(result: Result<Calibration, CalibrationError>) -> (String, Vec<Vec<String>>) {
    match result {
        Err(e @ CalibrationError::RankDeficient { .. }) => {
            let message = e.to_string();
            let CalibrationError::RankDeficient { keys, .. } = e else { unreachable!() };
            let keys = keys
                .into_iter()
                .map(|mut group| {
                    group.sort();
                    group
                })
                .collect();
            (message, keys)
        }
        Err(e) => panic!("expected a rank deficiency, got: {e}"),
        Ok(c) => panic!("expected a rank deficiency, got a fit: {}", c.report.table()),
    }
}
