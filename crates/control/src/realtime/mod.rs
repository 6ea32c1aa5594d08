//! Discrete real-time controllers: the proposed C1 (with H) and the baseline.
