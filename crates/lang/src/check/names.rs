//! Spellings of names: Greek letters and their ASCII names, and "did you mean" suggestions.
//!
//! A spec may write `σ` or `sigma`, `τ_max` or `tau_max`: both spell the same
//! name. [`canonical`] turns every Greek letter into its English name, and the
//! checker compares names in that form.

use std::borrow::Cow;

#[rustfmt::skip]
const GREEK: &[(char, &str)] = &[
    ('α', "alpha"), ('β', "beta"), ('γ', "gamma"), ('δ', "delta"), ('ε', "epsilon"),
    ('ϵ', "epsilon"), ('ζ', "zeta"), ('η', "eta"), ('θ', "theta"), ('ϑ', "theta"),
    ('ι', "iota"), ('κ', "kappa"), ('λ', "lambda"), ('μ', "mu"), ('µ', "mu"), ('ν', "nu"),
    ('ξ', "xi"), ('ο', "omicron"), ('π', "pi"), ('ρ', "rho"), ('σ', "sigma"), ('ς', "sigma"),
    ('τ', "tau"), ('υ', "upsilon"), ('φ', "phi"), ('ϕ', "phi"), ('χ', "chi"), ('ψ', "psi"),
    ('ω', "omega"),
    ('Α', "Alpha"), ('Β', "Beta"), ('Γ', "Gamma"), ('Δ', "Delta"), ('Ε', "Epsilon"),
    ('Ζ', "Zeta"), ('Η', "Eta"), ('Θ', "Theta"), ('Ι', "Iota"), ('Κ', "Kappa"),
    ('Λ', "Lambda"), ('Μ', "Mu"), ('Ν', "Nu"), ('Ξ', "Xi"), ('Ο', "Omicron"), ('Π', "Pi"),
    ('Ρ', "Rho"), ('Σ', "Sigma"), ('Τ', "Tau"), ('Υ', "Upsilon"), ('Φ', "Phi"), ('Χ', "Chi"),
    ('Ψ', "Psi"), ('Ω', "Omega"),
];

/// The name with every Greek letter spelled out (`τ_max` -> `tau_max`).
pub fn canonical(name: &str) -> Cow<'_, str> {
    if name.is_ascii() {
        return Cow::Borrowed(name);
    }
    let mut out = String::with_capacity(name.len() + 8);
    for c in name.chars() {
        match GREEK.iter().find(|(g, _)| *g == c) {
            Some((_, ascii)) => out.push_str(ascii),
            None => out.push(c),
        }
    }
    Cow::Owned(out)
}

/// Edit distance between two names, counting characters; swapping two
/// neighbours counts as one edit (optimal string alignment).
fn distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let mut d = vec![vec![0usize; b.len() + 1]; a.len() + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=a.len() {
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut best = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                best = best.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = best;
        }
    }
    d[a.len()][b.len()]
}

/// The candidate closest to `name`, if it is close enough to be a likely typo.
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let name_canonical = canonical(name).to_lowercase();
    let limit = (name_canonical.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .map(|c| (distance(&name_canonical, &canonical(c).to_lowercase()), c))
        .filter(|&(d, _)| d <= limit)
        .min_by(|a, b| a.0.cmp(&b.0).then_with(|| a.1.cmp(b.1)))
        .map(|(_, c)| c)
}

/// Up to `n` candidates close to `name`, nearest first, as "`a`, `b`".
pub fn nearest(name: &str, candidates: &[&str], n: usize) -> Option<String> {
    let key = canonical(name).to_lowercase();
    let mut scored: Vec<(usize, &str)> = candidates
        .iter()
        .map(|c| (distance(&key, &canonical(c).to_lowercase()), *c))
        .filter(|&(d, c)| d <= (key.chars().count().max(c.chars().count()) / 2).max(1))
        .collect();
    scored.sort();
    scored.dedup();
    let picked: Vec<String> = scored
        .iter()
        .take(n)
        .map(|(_, c)| format!("`{c}`"))
        .collect();
    (!picked.is_empty()).then(|| picked.join(", "))
}

/// Names people bring from legged_gym and Isaac Lab, and what to write here.
#[rustfmt::skip]
const FOREIGN_NAMES: &[(&str, &str)] = &[
    ("projected_gravity", "write `g`, gravity in the base frame"),
    ("base_lin_vel", "write `v` (base frame); `v_world`, `v_yaw` in the world and yaw frames"),
    ("root_lin_vel_b", "write `v` (base frame)"),
    ("root_lin_vel_w", "write `v_world`"),
    ("base_ang_vel", "write `omega` (`ω`, base frame); `omega_world`, `omega_yaw`"),
    ("root_ang_vel_b", "write `omega` (`ω`, base frame)"),
    ("root_ang_vel_w", "write `omega_world`"),
    ("dof_pos", "write `q`"),
    ("joint_pos", "write `q`"),
    ("dof_vel", "write `qd`"),
    ("joint_vel", "write `qd`"),
    ("torques", "write `tau` (`τ`)"),
    ("applied_torque", "write `tau` (`τ`)"),
    ("actions", "write `a`"),
    ("last_actions", "write `prev(a)`"),
    ("last_dof_vel", "write `prev(qd)`"),
    ("default_dof_pos", "write `q_default`"),
    ("default_joint_pos", "write `q_default`"),
    ("dof_pos_limits", "write `q_lo` and `q_hi`"),
    ("dof_vel_limits", "write `qd_max`"),
    ("torque_limits", "write `tau_max`"),
    ("commands", "write `cmd` (`cmd.xy`, `cmd.yaw`)"),
    ("contact_forces", "write `force` (per body, world frame)"),
    ("net_forces_w", "write `force` (per body, world frame)"),
    ("feet_air_time", "keep a `state` timer, as in `state air = (prev(air) + dt) * (1 - contact)`"),
    ("current_air_time", "keep a `state` timer, as in `state air = (prev(air) + dt) * (1 - contact)`"),
    ("base_height", "write `z`"),
    ("reset_buf", "write `done`"),
    ("time_out_buf", "write `timeout`"),
];

/// Functions of torch that people write, and ours.
const FOREIGN_FUNCTIONS: &[(&str, &str)] = &[
    ("square", "write a square as `x^2`"),
    ("clip", "`clamp(x, lo, hi)` (or `max(x, lo)`, `min(x, hi)`)"),
    (
        "where",
        "`select(condition, a, b)` or `if condition then a else b`",
    ),
    ("minimum", "`min(a, b)`"),
    ("maximum", "`max(a, b)`"),
    ("wrap_to_pi", "`wrap(angle)`"),
    ("arctan2", "`atan2(y, x)`"),
    ("arcsin", "`asin(x)`"),
    ("arccos", "`acos(x)`"),
    (
        "fmod",
        "`x % y` or `mod(x, y)` (floored: the result takes the sign of `y`)",
    ),
    (
        "modulo",
        "`x % y` or `mod(x, y)` (floored: the result takes the sign of `y`)",
    ),
    (
        "remainder",
        "`x % y` or `mod(x, y)` (floored: the result takes the sign of `y`)",
    ),
    (
        "rem",
        "`x % y` or `mod(x, y)` (floored: the result takes the sign of `y`)",
    ),
    ("fabs", "`abs(x)`"),
];

/// What to write for a name from legged_gym or Isaac Lab.
pub fn foreign_name(name: &str) -> Option<String> {
    FOREIGN_NAMES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(n, ours)| format!("`{n}` is legged_gym's or Isaac Lab's name: {ours}"))
}

pub fn foreign_function(name: &str) -> Option<String> {
    FOREIGN_FUNCTIONS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, ours)| format!("no `{name}` here: {ours}"))
}

/// `code` for a name that is no term of the spec (`terms`, any order), with
/// `label` at it and the closest term as help.
pub(crate) fn unknown_term(
    code: crate::diag::Code,
    ident: &crate::syntax::ast::Ident,
    mut terms: Vec<&str>,
    label: &str,
) -> crate::diag::Diagnostic {
    terms.sort();
    crate::diag::Diagnostic::new(code, format!("no term is named `{}`", ident.name))
        .label(ident.span, label)
        .maybe_help(did_you_mean(&ident.name, terms))
}

/// `did you mean `x`?` when there is a close candidate.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    suggest(name, candidates).map(|s| format!("did you mean `{s}`?"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greek_letters_spell_out() {
        assert_eq!(canonical("σ"), "sigma");
        assert_eq!(canonical("τ_max"), "tau_max");
        assert_eq!(canonical("ω"), "omega");
        assert_eq!(canonical("z_des"), "z_des");
        assert_eq!(canonical("Δz"), "Deltaz");
    }

    #[test]
    fn suggestions_find_typos_but_not_strangers() {
        let names = ["height", "z", "omega", "tau_max"];
        assert_eq!(suggest("hieght", names), Some("height"));
        assert_eq!(suggest("omgea", names), Some("omega"));
        assert_eq!(suggest("τ_mx", names), Some("tau_max"));
        assert_eq!(suggest("banana", names), None);
        assert_eq!(distance("kitten", "sitting"), 3);
        assert_eq!(distance("omgea", "omega"), 1);
    }
}
