//! Being written (see src/dataset/mod.rs).
