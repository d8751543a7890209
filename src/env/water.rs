//! Water (being written).
