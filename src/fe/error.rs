//! Typed errors of the FE layer (small and `Copy`: node ids, indices and values, no strings).

use super::beam::AxesError;
use super::model::Dof;

/// A malformed frame model or constraint set.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FeError {
    /// The model has no nodes.
    #[error("the model has no nodes")]
    Empty,
    /// Two nodes share an id.
    #[error("duplicate node id {0}")]
    DuplicateNode(usize),
    /// A node coordinate or frame entry is not finite, or a frame is not orthonormal.
    #[error("node {0}: non-finite coordinate or a frame that is not orthonormal")]
    BadNode(usize),
    /// Something names a node id that does not exist.
    #[error("{what} names missing node {node}")]
    MissingNode { what: &'static str, node: usize },
    /// A DoF index outside 0..6.
    #[error("{what}: node {node} has no dof {dof} (dofs are 0..6)")]
    BadDof { what: &'static str, node: usize, dof: Dof },
    /// An element's geometry is invalid.
    #[error("element {element}: {err}")]
    Element { element: usize, err: AxesError },
    /// An element names a material or section index that does not exist.
    #[error("element {element}: unknown {what} index {index}")]
    UnknownRef { element: usize, what: &'static str, index: usize },
    /// A property that must be positive (or non-negative) is not, or a value is NaN/inf.
    #[error("{what} {index}: invalid {field} = {value}")]
    BadValue { what: &'static str, index: usize, field: &'static str, value: f64 },
    /// A DoF is the slave of more than one constraint.
    #[error("node {node} dof {dof} is the slave of more than one constraint")]
    SlaveTwice { node: usize, dof: Dof },
    /// A slave DoF is also fixed.
    #[error("node {node} dof {dof} is both fixed and a constraint slave")]
    FixedSlave { node: usize, dof: Dof },
    /// The constraints form a cycle through this DoF.
    #[error("constraint cycle through node {node} dof {dof}")]
    Cycle { node: usize, dof: Dof },
    /// A chain of constraints (a slave whose master is itself a slave, ...) is longer than
    /// `limit`: resolved recursively, a longer chain could overflow the stack.
    #[error("constraint chain through node {node} dof {dof} is longer than {limit} links")]
    ChainTooLong { node: usize, dof: Dof, limit: usize },
    /// Every DoF is fixed or constrained.
    #[error("no free DoF left after fixing and constraining")]
    NoFreeDof,
}
