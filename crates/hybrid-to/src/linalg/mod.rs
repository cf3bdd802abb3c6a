//! Sparse symmetric linear algebra for the KKT systems of the solvers.
