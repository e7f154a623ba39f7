//! The tests the statistical plan (docs/study/plan.md) names: Welch's t and
//! Welch's ANOVA for means, the one-sided F test for two variances, Holm's
//! correction, and the power of the t and F tests at the seeds run. Each
//! takes the per-seed values of the variants (the seed is the unit).

use crate::analyse::stats::Spread;
use statrs::distribution::{
    ChiSquared, Continuous, ContinuousCDF, FisherSnedecor, Normal, StudentsT,
};

/// A test's statistic, degrees of freedom and p value.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Tested {
    pub statistic: f64,
    pub df: (f64, f64),
    pub p: f64,
}

/// Mean, sample variance and size of the finite values ([`Spread`]);
/// `None` below two.
fn moments(values: &[f64]) -> Option<(f64, f64, f64)> {
    let s = Spread::of(values)?;
    Some((s.mean, s.variance?, s.n as f64))
}

/// Welch's t test that `a`'s mean is greater than `b`'s (one-sided);
/// `None` below two values each or without spread.
pub fn welch_greater(a: &[f64], b: &[f64]) -> Option<Tested> {
    let ((ma, va, na), (mb, vb, nb)) = (moments(a)?, moments(b)?);
    let (sa, sb) = (va / na, vb / nb);
    if sa + sb <= 0.0 {
        return None;
    }
    let statistic = (ma - mb) / (sa + sb).sqrt();
    let df = (sa + sb).powi(2) / (sa * sa / (na - 1.0) + sb * sb / (nb - 1.0));
    let t = StudentsT::new(0.0, 1.0, df).ok()?;
    Some(Tested {
        statistic,
        df: (df, 0.0),
        p: t.sf(statistic),
    })
}

/// Welch's ANOVA: are the groups' means equal? (Unequal variances allowed.)
/// `None` below two groups of two values with spread.
pub fn welch_anova(groups: &[Vec<f64>]) -> Option<Tested> {
    let m: Vec<(f64, f64, f64)> = groups.iter().map(|g| moments(g)).collect::<Option<_>>()?;
    let k = m.len() as f64;
    if m.len() < 2 || m.iter().any(|&(_, v, _)| v <= 0.0) {
        return None;
    }
    let w: Vec<f64> = m.iter().map(|&(_, v, n)| n / v).collect();
    let total: f64 = w.iter().sum();
    let grand = m
        .iter()
        .zip(&w)
        .map(|(&(mean, _, _), w)| w * mean)
        .sum::<f64>()
        / total;
    let between = (m.iter().zip(&w))
        .map(|(&(mean, _, _), w)| w * (mean - grand).powi(2))
        .sum::<f64>()
        / (k - 1.0);
    let spread: f64 = (m.iter().zip(&w))
        .map(|(&(_, _, n), w)| (1.0 - w / total).powi(2) / (n - 1.0))
        .sum();
    let statistic = between / (1.0 + 2.0 * (k - 2.0) / (k * k - 1.0) * spread);
    let df = (k - 1.0, (k * k - 1.0) / (3.0 * spread));
    let f = FisherSnedecor::new(df.0, df.1).ok()?;
    Some(Tested {
        statistic,
        df,
        p: f.sf(statistic),
    })
}

/// The classic one-way ANOVA: do the groups' means differ? (Equal
/// variances assumed; the sweep's scales of one form.) `None` below two
/// groups of two values, or without spread within them.
pub fn one_way_anova(groups: &[Vec<f64>]) -> Option<Tested> {
    let m: Vec<(f64, f64, f64)> = groups.iter().map(|g| moments(g)).collect::<Option<_>>()?;
    let k = m.len() as f64;
    let total: f64 = m.iter().map(|&(_, _, n)| n).sum();
    let grand = m.iter().map(|&(mean, _, n)| n * mean).sum::<f64>() / total;
    let between = m
        .iter()
        .map(|&(mean, _, n)| n * (mean - grand).powi(2))
        .sum::<f64>();
    let within = m.iter().map(|&(_, var, n)| (n - 1.0) * var).sum::<f64>();
    if m.len() < 2 || within <= 0.0 {
        return None;
    }
    let df = (k - 1.0, total - k);
    let statistic = (between / df.0) / (within / df.1);
    let f = FisherSnedecor::new(df.0, df.1).ok()?;
    Some(Tested {
        statistic,
        df,
        p: f.sf(statistic),
    })
}

/// The F test that `a`'s variance is smaller than `b`'s (one-sided).
pub fn variance_smaller(a: &[f64], b: &[f64]) -> Option<Tested> {
    let ((_, va, na), (_, vb, nb)) = (moments(a)?, moments(b)?);
    if vb <= 0.0 {
        return None;
    }
    let df = (na - 1.0, nb - 1.0);
    let f = FisherSnedecor::new(df.0, df.1).ok()?;
    let statistic = va / vb;
    Some(Tested {
        statistic,
        df,
        p: f.cdf(statistic),
    })
}

/// Holm's step-down adjustment of p values (the order of `ps` kept).
pub fn holm(ps: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..ps.len()).collect();
    order.sort_by(|&i, &j| ps[i].total_cmp(&ps[j]));
    let m = ps.len() as f64;
    let mut adjusted = vec![0.0; ps.len()];
    let mut running: f64 = 0.0;
    for (rank, &i) in order.iter().enumerate() {
        running = running.max(((m - rank as f64) * ps[i]).min(1.0));
        adjusted[i] = running;
    }
    adjusted
}

/// The power of the one-sided two-sample t test at level `alpha` for a
/// true difference of `d` standard deviations (equal variances, `n_a` and
/// `n_b` seeds): the noncentral t's tail, integrated over the chi-square
/// of the pooled variance.
pub fn t_power(n_a: usize, n_b: usize, d: f64, alpha: f64) -> Option<f64> {
    if n_a < 2 || n_b < 2 {
        return None;
    }
    let df = (n_a + n_b - 2) as f64;
    let critical = StudentsT::new(0.0, 1.0, df).ok()?.inverse_cdf(1.0 - alpha);
    let shift = d / (1.0 / n_a as f64 + 1.0 / n_b as f64).sqrt();
    let (normal, chi) = (Normal::new(0.0, 1.0).ok()?, ChiSquared::new(df).ok()?);
    // Simpson's rule over the chi-square's mass (mean df, sd sqrt(2 df)).
    let top = df + 12.0 * (2.0 * df).sqrt();
    let steps = 4000;
    let h = top / steps as f64;
    let f = |v: f64| chi.pdf(v) * normal.sf(critical * (v / df).sqrt() - shift);
    let inner: f64 = (1..steps)
        .map(|i| f(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 })
        .sum();
    Some(((f(1e-12) + inner + f(top)) * h / 3.0).clamp(0.0, 1.0))
}

/// The power of the one-sided F test at level `alpha` when the true
/// variance of `b` is `ratio` times that of `a` (`n_a`, `n_b` seeds).
pub fn f_power(n_a: usize, n_b: usize, ratio: f64, alpha: f64) -> Option<f64> {
    if n_a < 2 || n_b < 2 {
        return None;
    }
    let f = FisherSnedecor::new((n_a - 1) as f64, (n_b - 1) as f64).ok()?;
    Some(f.cdf(f.inverse_cdf(alpha) * ratio))
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference values: SciPy 1.17 (`ttest_ind(equal_var=False,
    // alternative="greater")`, the Welch ANOVA formula, `f.cdf`,
    // `nct.sf`), on these samples.
    const A: [f64; 5] = [59.58, 59.81, 60.13, 59.64, 59.78];
    const B: [f64; 5] = [53.6, 55.47, 54.2, 55.1, 54.43];
    const C: [f64; 5] = [52.33, 56.9, 55.0, 54.5, 55.9];

    fn near(got: f64, want: f64, rel: f64) -> bool {
        (got - want).abs() <= rel * want.abs()
    }

    #[test]
    fn welch_t_matches_scipy() {
        let t = welch_greater(&A, &B).unwrap();
        assert!(near(t.statistic, 15.185616537157214, 1e-9), "{t:?}");
        assert!(near(t.df.0, 4.663370129806062, 1e-9), "{t:?}");
        assert!(near(t.p, 1.8877794537797465e-05, 1e-6), "{t:?}");
        // The other direction is not significant.
        assert!(welch_greater(&B, &A).unwrap().p > 0.99);
    }

    #[test]
    fn welch_anova_matches_its_formula_in_scipy() {
        let groups = [A.to_vec(), B.to_vec(), C.to_vec()];
        let t = welch_anova(&groups).unwrap();
        assert!(near(t.statistic, 118.38513973276208, 1e-9), "{t:?}");
        assert!(near(t.df.1, 5.8163988906274975, 1e-9), "{t:?}");
        assert!(near(t.p, 1.941324500589491e-05, 1e-6), "{t:?}");
        assert!(welch_anova(&[A.to_vec()]).is_none());
    }

    #[test]
    fn one_way_anova_matches_scipy() {
        let groups = [A[..3].to_vec(), B[..3].to_vec(), C[..3].to_vec()];
        let t = one_way_anova(&groups).unwrap();
        assert!(near(t.statistic, 13.282279755215539, 1e-9), "{t:?}");
        assert!(near(t.p, 0.0062548676859038215, 1e-6), "{t:?}");
        assert!(one_way_anova(&[vec![1.0, 1.0], vec![2.0, 2.0]]).is_none());
    }

    #[test]
    fn the_variance_test_and_holm_match_scipy() {
        let t = variance_smaller(&A, &B).unwrap();
        assert!(near(t.statistic, 0.08349940579577785, 1e-9), "{t:?}");
        assert!(near(t.p, 0.01690147496645746, 1e-6), "{t:?}");
        // Holm: sorted 0.01 (x3), 0.02 (x2), 0.04 (x1), kept monotone.
        let adjusted = holm(&[0.04, 0.01, 0.02]);
        let want = [0.04, 0.03, 0.04];
        for (g, w) in adjusted.iter().zip(want) {
            assert!((g - w).abs() < 1e-12, "{adjusted:?}");
        }
    }

    #[test]
    fn powers_match_scipy() {
        // Ten seeds a side: a variance ratio of 2.01 (the paper's DRS over
        // PBRS) is found a quarter of the time; a difference of one
        // standard deviation about 69 % of the time.
        assert!(near(
            f_power(10, 10, 2.01, 0.05).unwrap(),
            0.25270915317145026,
            1e-6
        ));
        assert!(near(
            t_power(10, 10, 1.0, 0.05).unwrap(),
            0.6935574919366614,
            1e-4
        ));
        assert!(near(
            t_power(10, 10, 2.0, 0.05).unwrap(),
            0.9959898465681492,
            1e-4
        ));
    }
}
