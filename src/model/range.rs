//! Range checks of parameters: an out-of-range value names its key, the value and
//! the allowed range.

/// A value outside its allowed range: names the key, the value and the range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key `{key}` = {value} is out of range: allowed {allowed}")]
pub struct RangeError {
    /// Dotted key as written in a scenario file, e.g. `model.dt`.
    pub key: String,
    /// The offending value, as text.
    pub value: String,
    /// Human-readable allowed range.
    pub allowed: String,
}

/// Check `lo <= v <= hi` (with `lo_open`/`hi_open` making an end strict), finite.
pub fn check_range(
    key: &str,
    v: f64,
    lo: f64,
    lo_open: bool,
    hi: f64,
    hi_open: bool,
) -> Result<(), RangeError> {
    let ok_lo = if lo_open { v > lo } else { v >= lo };
    let ok_hi = if hi_open { v < hi } else { v <= hi };
    if v.is_finite() && ok_lo && ok_hi {
        Ok(())
    } else {
        let l = if lo_open { "<" } else { "<=" };
        let h = if hi_open { "<" } else { "<=" };
        Err(RangeError {
            key: key.to_string(),
            value: format!("{v}"),
            allowed: format!(
                "{lo} {l} {} {h} {hi}",
                key.rsplit('.').next().unwrap_or(key)
            ),
        })
    }
}
