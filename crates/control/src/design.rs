//! The paper's design: Q(s), C0(s), C1(s), T0(s) and the prefilter H(s).
