//! Exact-delay analysis: crossings and margins, closed-loop stability, robust stability, VM map.
