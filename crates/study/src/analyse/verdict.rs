//! A finding's verdict: reproduced, not reproduced, or not comparable at
//! the study's scale, each with the reason the rule gives.

/// A plain verdict on one finding.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Verdict {
    Reproduced(String),
    /// The paper's direction, without a significant test (the plan's rule).
    SameDirection(String),
    /// Significant, but larger than the paper's words ("slightly") allow.
    LargerThanPaper(String),
    NotReproduced(String),
    NotComparable(String),
}

/// A finding: what was measured (`M`, numbers), and the verdict on it.
#[derive(Clone, Debug)]
pub(crate) struct Finding<M> {
    pub measured: M,
    pub verdict: Verdict,
}
