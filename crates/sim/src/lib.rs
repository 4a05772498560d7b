//! sim (SKELETON, being written).
