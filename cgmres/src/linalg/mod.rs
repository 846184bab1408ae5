//! Linear algebra: the named vector kernels (each also compiled for AVX) and matrix-free GMRES.

pub(crate) mod gmres;
pub(crate) mod vector;
