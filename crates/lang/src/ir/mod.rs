//! The arena IR: lowering from the checked AST, folding, sharing, variants, and the text dump.
//!
//! A [`Program`] is one variant of a spec: an arena of typed nodes (scalar or
//! fixed-length vector), constants folded and common subexpressions shared
//! across all terms, and the list of terms that read it. Its text form
//! ([`Program::dump`]) is stable and is what snapshot tests pin down; its
//! [`Program::fingerprint`] identifies it in checkpoints.

mod builder;
mod dump;
mod lower;
mod node;

pub use crate::check::{Form, Shaping, ShapingOrigin};
pub use lower::{lower, lower_scaled};
pub use node::{BinOp, Handle, Node, NodeData, ReduceOp, UnOp};

use pbrsc_schema::SignalId;

/// What a term is, for logging and for comparing variants.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TermMeta {
    pub name: String,
    pub form: Form,
    /// Part of the baseline. Every `shape` term (in whatever form it was
    /// lowered to) and every `potential` term is not: the study compares
    /// variants by the accumulated baseline terms alone.
    pub baseline: bool,
}

/// How a term's value becomes its reward.
#[derive(Clone, Debug, PartialEq)]
pub struct TermDef {
    /// The weight the evaluator multiplies by: the spec's, times `scale`.
    pub weight: f64,
    /// The factor a [`WeightScale`] put on the spec's weight (1 when none did).
    pub scale: f64,
    /// The node holding `f(s')` (a reward) or `Phi(s')` (a potential).
    pub value: Handle,
    /// Clipped with the total under `only_positive`.
    pub clipped: bool,
    /// The factor on `weight` over training (`curriculum`): the evaluator
    /// multiplies by it once told the progress.
    pub curriculum: Option<crate::check::Schedule>,
}

/// A factor on one term's weight in the variant being compiled, applied
/// where weights are lowered: `pbrsc train --weight height=2` and the
/// weight sweeps. Written `NAME=SCALE`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WeightScale {
    pub term: String,
    pub scale: f64,
}

impl std::str::FromStr for WeightScale {
    type Err = String;

    /// `height=2`, `orientation=0.5`.
    fn from_str(text: &str) -> Result<WeightScale, String> {
        let (term, scale) = text
            .split_once('=')
            .ok_or_else(|| format!("`{text}`: expected NAME=SCALE, e.g. height=2"))?;
        let term = term.trim();
        if term.is_empty() {
            return Err(format!("`{text}`: the term name is missing"));
        }
        let scale: f64 = scale
            .trim()
            .parse()
            .map_err(|_| format!("`{text}`: `{}` is not a number", scale.trim()))?;
        if !(scale.is_finite() && scale > 0.0) {
            return Err(format!(
                "`{text}`: a scale must be a positive finite number"
            ));
        }
        Ok(WeightScale {
            term: term.to_string(),
            scale,
        })
    }
}

/// A `state` of the spec: its value node, recorded after every step so that
/// `Node::Recur` can read it back.
#[derive(Clone, Debug, PartialEq)]
pub struct StateInfo {
    pub name: String,
    pub value: Handle,
}

/// A signal of the schema the program was compiled against.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SignalInfo {
    pub name: String,
    pub width: usize,
    /// How each component is named in the dump (`x`, `yaw`, `L.knee`), when it has a name.
    pub component_names: Option<Vec<String>>,
}

/// One compiled variant of a spec.
#[derive(Clone, Debug)]
pub struct Program {
    pub env: String,
    pub signals: Vec<SignalInfo>,
    pub nodes: Vec<NodeData>,
    pub terms: Vec<TermMeta>,
    pub defs: Vec<TermDef>,
    pub states: Vec<StateInfo>,
    /// The spec's scheduled constants, by `Node::Param`'s index.
    pub params: Vec<crate::check::ParamDef>,
    pub shaping: Shaping,
    pub shaping_origin: ShapingOrigin,
    pub gamma_s: f64,
    pub dt: Option<SignalId>,
    pub done: Option<SignalId>,
    pub only_positive: bool,
}

impl Program {
    /// The schema name (`humanoid`).
    pub fn env(&self) -> &str {
        &self.env
    }

    /// Every term, in spec order (the order of the evaluator's term columns).
    pub fn terms(&self) -> &[TermMeta] {
        &self.terms
    }

    /// How each term (same order as [`Program::terms`]) turns its value into reward.
    pub fn term_defs(&self) -> &[TermDef] {
        &self.defs
    }

    /// The spec's scheduled constants, by `Node::Param`'s index (every one,
    /// whether or not a term of this variant reads it).
    pub fn params(&self) -> &[crate::check::ParamDef] {
        &self.params
    }

    /// The spec's states that some node reads back, by `Node::Recur`'s index.
    pub fn states(&self) -> &[StateInfo] {
        &self.states
    }

    pub fn node(&self, h: Handle) -> &NodeData {
        &self.nodes[h.index()]
    }

    /// The layout of the signal batch the program reads.
    pub fn signals(&self) -> &[SignalInfo] {
        &self.signals
    }

    /// The column of each signal's first component (see [`pbrsc_schema::first_columns`]).
    pub fn first_columns(&self) -> Vec<usize> {
        let widths: Vec<usize> = self.signals.iter().map(|s| s.width).collect();
        pbrsc_schema::first_columns(&widths)
    }

    pub fn shaping(&self) -> Shaping {
        self.shaping
    }

    /// The study variant this program is: its shaping form, or the baseline
    /// when it has no shaping terms at all, whatever its setting says.
    pub fn variant(&self) -> Shaping {
        if self.terms.iter().all(|t| t.baseline) {
            Shaping::Off
        } else {
            self.shaping
        }
    }

    pub fn gamma_s(&self) -> f64 {
        self.gamma_s
    }

    /// The signal that reward-form weights are multiplied by (`dt`), if they are scaled.
    pub fn dt_signal(&self) -> Option<SignalId> {
        self.dt
    }

    /// The episode-end flag that zeroes potentials, if the program has any.
    pub fn done_signal(&self) -> Option<SignalId> {
        self.done
    }

    pub fn only_positive(&self) -> bool {
        self.only_positive
    }

    /// Signals the program reads (its terms' loads, `dt` and `done`), in schema order.
    pub fn signals_read(&self) -> Vec<SignalId> {
        let mut read: Vec<SignalId> = self
            .nodes
            .iter()
            .filter_map(|n| match &n.node {
                Node::Load { signal, .. } => Some(*signal),
                _ => None,
            })
            .chain(self.dt)
            .chain(self.done)
            .collect();
        read.sort();
        read.dedup();
        read
    }

    /// The stable text form.
    pub fn dump(&self) -> String {
        dump::dump(self)
    }

    /// A hash of the dump (FNV-1a, 64 bits, hex): equal programs, equal fingerprints.
    pub fn fingerprint(&self) -> String {
        let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
        for byte in self.dump().bytes() {
            hash ^= byte as u64;
            hash = hash.wrapping_mul(0x0000_0100_0000_01b3);
        }
        format!("{hash:016x}")
    }
}

#[cfg(test)]
mod tests;
