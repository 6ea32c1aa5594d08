//! Transport delays as ring buffers of whole samples.
//!
//! ```text
//! push(x[k]) ──▶ [ x[k-1] … x[k-d] ] ──▶ returns x[k-d]   (0 before the line has filled)
//! ```

/// A delay of a whole number of samples (0 = pass-through).
#[derive(Debug, Clone, PartialEq)]
pub struct DelayLine {
    buf: Vec<f64>,
    pos: usize,
}

impl DelayLine {
    /// A line delaying by `samples` samples, initially full of zeros.
    #[must_use]
    pub fn new(samples: usize) -> Self {
        Self {
            buf: vec![0.0; samples],
            pos: 0,
        }
    }

    /// The delay in samples.
    #[must_use]
    pub fn samples(&self) -> usize {
        self.buf.len()
    }

    /// Pushes `x` and returns the sample pushed `samples()` calls ago (`x` itself for a
    /// zero delay).
    pub fn push(&mut self, x: f64) -> f64 {
        if self.buf.is_empty() {
            return x;
        }
        let out = std::mem::replace(&mut self.buf[self.pos], x);
        self.pos += 1;
        if self.pos == self.buf.len() {
            self.pos = 0;
        }
        out
    }

    /// Empties the line (all zeros).
    pub fn reset(&mut self) {
        self.buf.iter_mut().for_each(|v| *v = 0.0);
        self.pos = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_by_exactly_n_samples() {
        let mut d = DelayLine::new(3);
        let out: Vec<f64> = (1..=7).map(|k| d.push(f64::from(k))).collect();
        assert_eq!(out, vec![0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]);
        d.reset();
        assert_eq!(d.push(9.0), 0.0);
        let mut z = DelayLine::new(0);
        assert_eq!(z.push(5.0), 5.0);
    }
}
