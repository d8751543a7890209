//! Obstacles (being written).
