//! logio (SKELETON, being written).
