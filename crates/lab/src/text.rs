//! Numbers as supertwist's text outputs print them (tables, summaries, messages).

/// Four significant digits, fixed where that reads well, scientific otherwise.
pub fn format_value(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (0.01..10_000.0).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.3e}")
    }
}
