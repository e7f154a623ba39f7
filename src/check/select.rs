//! Selecting components: `v.x`, `cmd.xy`, `q[3]`, `q[L.knee]`, `q[knee]`, `q[L]`, `q[0..5]`.
//!
//! A selection of a signal stays a signal read (of fewer components); a
//! selection of a computed vector becomes a `Pick` node.

use super::context::{Checker, Labels};
use super::hir::{ExprId, HKind, Ty};
use super::names::{canonical, did_you_mean};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{Ident, IndexItem};

/// The components `.member` names: one whole name (`yaw`), or one-letter
/// names run together (`xy`).
fn swizzle(names: &[&str], member: &str) -> Option<Vec<u16>> {
    if let Some(i) = names.iter().position(|n| *n == member) {
        return Some(vec![i as u16]);
    }
    member
        .chars()
        .map(|c| {
            names
                .iter()
                .position(|n| n.len() == c.len_utf8() && n.starts_with(c))
                .map(|i| i as u16)
        })
        .collect()
}

/// Components an index item selects, and whether it names exactly one.
struct Selection {
    components: Vec<u16>,
    single: bool,
}

impl Checker<'_> {
    pub(crate) fn member(&mut self, base: ExprId, member: &Ident, span: Span) -> Option<ExprId> {
        let names = self.component_names(base, member)?;
        let Some(components) = swizzle(&names, &member.name) else {
            let help = did_you_mean(&member.name, names.iter().copied())
                .unwrap_or_else(|| format!("its components are {}", names.join(", ")));
            self.report(
                Diagnostic::new(
                    Code::UnknownComponent,
                    format!("no component `{}`", member.name),
                )
                .label(member.span, format!("not one of {}", names.join(", ")))
                .help(help),
            );
            return None;
        };
        let picked: Vec<&'static str> = components.iter().map(|&c| names[c as usize]).collect();
        let single = components.len() == 1;
        Some(self.select(base, components, single, span, Labels::Components(picked)))
    }

    /// The names of `base`'s components, or why `.member` cannot apply to it.
    fn component_names(&mut self, base: ExprId, member: &Ident) -> Option<Vec<&'static str>> {
        let name = &member.name;
        let d = match (self.ty(base), self.facts(base).labels.clone()) {
            (Ty::Vector(_), Labels::Components(names)) => return Some(names),
            (Ty::Scalar, _) => Diagnostic::new(
                Code::NotAVector,
                format!("a scalar has no component `{name}`"),
            )
            .label(self.span(base), "this is a scalar")
            .help("components belong to vectors, like `v.x` or `cmd.xy`"),
            (_, Labels::Joints) => Diagnostic::new(
                Code::UnknownComponent,
                format!("a per-joint vector has no component `{name}`"),
            )
            .label(member.span, "joints are not selected with `.`")
            .help(format!(
                "select joints by index or name, as in `[{name}]` or `[L.knee]`"
            )),
            (_, Labels::None) => Diagnostic::new(
                Code::UnknownComponent,
                format!("this vector has no named component `{name}`"),
            )
            .label(member.span, "its components have no names")
            .help("select components by number, as in `[0]`"),
        };
        self.report(d);
        None
    }

    pub fn index(&mut self, base: ExprId, items: &[IndexItem], span: Span) -> Option<ExprId> {
        let Ty::Vector(len) = self.ty(base) else {
            self.report(
                Diagnostic::new(Code::NotAVector, "a scalar cannot be indexed")
                    .label(self.span(base), "this is a scalar")
                    .help("indices select components of vectors, like `q[3]`"),
            );
            return None;
        };
        let labels = self.facts(base).labels.clone();
        let selections: Vec<Option<Selection>> = items
            .iter()
            .map(|item| self.index_item(item, len, &labels))
            .collect();
        let selections: Vec<Selection> = selections.into_iter().collect::<Option<_>>()?;
        let single = selections.len() == 1 && selections[0].single;
        let components: Vec<u16> = selections.into_iter().flat_map(|s| s.components).collect();
        let picked_labels = match &labels {
            Labels::Components(names) => {
                Labels::Components(components.iter().map(|&c| names[c as usize]).collect())
            }
            _ => Labels::None,
        };
        Some(self.select(base, components, single, span, picked_labels))
    }

    /// `base` restricted to `components`; one component alone is a scalar
    /// when `single` (it was named as one, like `q[3]`, not `q[knee]`).
    fn select(
        &mut self,
        base: ExprId,
        components: Vec<u16>,
        single: bool,
        span: Span,
        labels: Labels,
    ) -> ExprId {
        let ty = if single {
            Ty::Scalar
        } else {
            Ty::Vector(components.len() as u16)
        };
        let labels = if single { Labels::None } else { labels };
        let kind = match &self.hir.get(base).kind {
            HKind::Signal {
                signal,
                components: have,
            } => HKind::Signal {
                signal: *signal,
                components: components.iter().map(|&c| have[c as usize]).collect(),
            },
            _ => HKind::Pick { base, components },
        };
        self.add(kind, ty, span, labels)
    }

    fn index_item(&mut self, item: &IndexItem, len: u16, labels: &Labels) -> Option<Selection> {
        let span = item.span();
        let out_of_range = |what: String| {
            Diagnostic::new(
                Code::BadIndex,
                format!("{what} is out of range for a {len}-vector"),
            )
            .label(span, format!("indices run from 0 to {}", len - 1))
        };
        match item {
            IndexItem::Int(i, _) => {
                if *i >= len as u64 {
                    self.report(out_of_range(format!("index {i}")));
                    return None;
                }
                Some(Selection {
                    components: vec![*i as u16],
                    single: true,
                })
            }
            IndexItem::Range(a, b, _) => {
                if a >= b || *b > len as u64 {
                    let d = if a >= b {
                        Diagnostic::new(Code::BadIndex, format!("the range {a}..{b} is empty"))
                            .label(span, "the end is exclusive and must be after the start")
                    } else {
                        out_of_range(format!("the range {a}..{b}"))
                    };
                    self.report(d);
                    return None;
                }
                Some(Selection {
                    components: (*a as u16..*b as u16).collect(),
                    single: false,
                })
            }
            IndexItem::Qualified { side, name } => self.qualified_joint(side, name, labels, span),
            IndexItem::Name(name) => self.named_index(name, labels),
        }
    }

    fn require_joints(&mut self, labels: &Labels, span: Span, what: &str) -> bool {
        if *labels == Labels::Joints {
            return true;
        }
        self.report(
            Diagnostic::new(
                Code::BadIndex,
                format!("{what} selects joints, but this is not a per-joint vector"),
            )
            .label(span, "a joint name")
            .help("joint names index per-joint signals such as `q`, `qd`, `tau`, `a`"),
        );
        false
    }

    fn qualified_joint(
        &mut self,
        side: &Ident,
        name: &Ident,
        labels: &Labels,
        span: Span,
    ) -> Option<Selection> {
        let written = format!("{}.{}", side.name, name.name);
        if !self.require_joints(labels, span, &format!("`{written}`")) {
            return None;
        }
        if let Some(i) = self
            .schema
            .joint_index(Some(&side.name), &canonical(&name.name))
        {
            return Some(Selection {
                components: vec![i as u16],
                single: true,
            });
        }
        let qualified: Vec<String> = self
            .schema
            .joints
            .iter()
            .filter_map(|j| j.side.map(|s| format!("{s}.{}", j.base)))
            .collect();
        self.report(
            Diagnostic::new(
                Code::BadIndex,
                format!("the robot has no joint `{written}`"),
            )
            .label(span, "unknown joint")
            .maybe_help(did_you_mean(&written, qualified.iter().map(String::as_str))),
        );
        None
    }

    fn named_index(&mut self, name: &Ident, labels: &Labels) -> Option<Selection> {
        if let Labels::Components(names) = labels {
            if let Some(i) = names.iter().position(|n| *n == name.name) {
                return Some(Selection {
                    components: vec![i as u16],
                    single: true,
                });
            }
            self.report(
                Diagnostic::new(Code::BadIndex, format!("no component `{}`", name.name))
                    .label(name.span, format!("not one of {}", names.join(", ")))
                    .maybe_help(did_you_mean(&name.name, names.iter().copied())),
            );
            return None;
        }
        if !self.require_joints(labels, name.span, &format!("`{}`", name.name)) {
            return None;
        }
        let schema = self.schema;
        let key = canonical(&name.name);
        if let Some(i) = schema.joint_index(None, &key) {
            return Some(Selection {
                components: vec![i as u16],
                single: true,
            });
        }
        let by_base = schema.joints_named(&key);
        if !by_base.is_empty() {
            return Some(Selection {
                components: by_base.into_iter().map(|i| i as u16).collect(),
                single: false,
            });
        }
        let by_side: Vec<u16> = (0..schema.joints.len())
            .filter(|&i| schema.joints[i].side == Some(key.as_ref()))
            .map(|i| i as u16)
            .collect();
        if !by_side.is_empty() {
            return Some(Selection {
                components: by_side,
                single: false,
            });
        }
        let mut candidates: Vec<&str> = schema
            .joints
            .iter()
            .flat_map(|j| [j.full, j.base])
            .collect();
        candidates.extend(schema.joints.iter().filter_map(|j| j.side));
        candidates.sort();
        candidates.dedup();
        self.report(
            Diagnostic::new(
                Code::BadIndex,
                format!("the robot has no joint `{}`", name.name),
            )
            .label(name.span, "unknown joint")
            .maybe_help(did_you_mean(&name.name, candidates)),
        );
        None
    }
}
