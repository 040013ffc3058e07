//! Ratios with an explicit "undefined".

/// `num / den`, or `None` (undefined) when `den == 0` (so 0/0 is undefined, not 0 or NaN).
///
/// ```
/// use scanbench::score::ratio;
/// assert_eq!(ratio(3.0, 4.0), Some(0.75));
/// assert_eq!(ratio(0.0, 0.0), None);
/// ```
pub fn ratio(num: f64, den: f64) -> Option<f64> {
    if den == 0.0 { None } else { Some(num / den) }
}

/// Formats an optional ratio with `digits` decimals, `undefined` for `None`.
pub(crate) fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) => format!("{x:.digits$}"),
        None => "undefined".to_string(),
    }
}
