//! Reference data shipped in `data/reference/` (each file keeps its
//! provenance header), embedded at compile time so runs do not depend on
//! the working directory.

/// Parse the numeric rows of a reference CSV: `#` lines and the header are
/// skipped; empty cells become NaN.
pub fn table(text: &str) -> Vec<Vec<f64>> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .map(|l| l.split(',').map(|c| c.trim().parse().unwrap_or(f64::NAN)).collect())
        .collect()
}

/// Martin & Moyce (1952) Table 2: surge front Z = x/a against T = t sqrt(2g/a).
pub fn martin_moyce_front() -> Vec<(f64, f64)> {
    table(include_str!("../../../data/reference/martin_moyce_1952_front_n2eq2_a2.25in_table2.csv"))
        .into_iter()
        .map(|r| (r[0], r[1]))
        .collect()
}

/// Martin & Moyce (1952) Table 6: residual height H = h/(2a) against tau = t sqrt(g/a).
pub fn martin_moyce_height() -> Vec<(f64, f64)> {
    table(include_str!("../../../data/reference/martin_moyce_1952_height_n2eq2_a2.25in_table6.csv"))
        .into_iter()
        .map(|r| (r[0], r[1]))
        .collect()
}

/// Linear interpolation of a time series `(t, y)` (sorted by t) at `t`;
/// `None` outside its range.
pub fn interpolate(series: &[(f64, f64)], t: f64) -> Option<f64> {
    if series.is_empty() || t < series[0].0 || t > series[series.len() - 1].0 {
        return None;
    }
    let k = series.partition_point(|p| p.0 <= t);
    if k == 0 {
        return Some(series[0].1);
    }
    if k == series.len() {
        return Some(series[k - 1].1);
    }
    let (a, b) = (series[k - 1], series[k]);
    if b.0 == a.0 {
        return Some(a.1);
    }
    Some(a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0))
}

/// Mean relative deviation `mean |y_sim - y_ref| / |y_ref|` and its signed
/// mean, over the reference points with `lo < x <= hi` that the simulated
/// series covers; also the number of points used.
pub fn mean_relative_deviation(
    sim: &[(f64, f64)],
    reference: &[(f64, f64)],
    lo: f64,
    hi: f64,
) -> (f64, f64, usize) {
    let (mut abs, mut signed, mut n) = (0.0, 0.0, 0usize);
    for &(x, y) in reference.iter().filter(|p| p.0 > lo && p.0 <= hi) {
        if let Some(s) = interpolate(sim, x) {
            abs += (s - y).abs() / y.abs();
            signed += (s - y) / y.abs();
            n += 1;
        }
    }
    if n == 0 {
        (f64::NAN, f64::NAN, 0)
    } else {
        (abs / n as f64, signed / n as f64, n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_load_with_their_points() {
        let front = martin_moyce_front();
        assert_eq!(front.len(), 16);
        assert_eq!(front[0], (0.0, 1.0));
        assert_eq!(front[15], (3.33, 4.11));
        let h = martin_moyce_height();
        assert_eq!(h[1], (0.56, 0.94));
    }

    #[test]
    fn deviation_of_a_shifted_series() {
        let reference = vec![(1.0, 2.0), (2.0, 4.0)];
        let sim = vec![(0.0, 0.0), (3.0, 6.6)]; // y = 2.2 x: 10 % ahead
        let (abs, signed, n) = mean_relative_deviation(&sim, &reference, 0.0, 3.0);
        assert_eq!(n, 2);
        assert!((abs - 0.1).abs() < 1e-12 && (signed - 0.1).abs() < 1e-12);
        assert_eq!(interpolate(&sim, 4.0), None);
    }
}
