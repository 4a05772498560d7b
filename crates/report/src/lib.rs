//! report (SKELETON, being written).
