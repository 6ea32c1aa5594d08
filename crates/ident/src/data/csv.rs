//! A streaming CSV reader of measured records: one pass, one line buffer, two `f64`
//! columns kept (a 10-million-row file holds 160 MB of samples, no strings).
//!
//! ```text
//! lines starting with `#` and blank lines: skipped
//! the first other line: the header (`,`, `;` or tab separated; quotes and spaces trimmed)
//! every row: time (or the row index · dt without a time column), torque, rate
//!   first 1000 steps buffered ─▶ dt (the `dt_s` given, or their median) and t0
//!   each row: k = (t − t0)/dt, refused off the grid (> 0.1 dt) or not increasing,
//!             a jump of k marks the samples between missing; NaN/empty cells: missing
//! ```

use std::io::BufRead;

use super::{MAX_SAMPLES, MeasuredRecord};
use crate::error::{Error, Result};

/// The columns to read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CsvColumns {
    /// Time stamps (s); `None` to take the row index times `dt_s`.
    pub time: Option<String>,
    /// Torque (N·m), the plant's input.
    pub input: String,
    /// Hub rate (rad/s), the plant's output.
    pub output: String,
}

impl Default for CsvColumns {
    fn default() -> Self {
        Self {
            time: Some("time_s".into()),
            input: "torque_nm".into(),
            output: "hub_rate_rad_s".into(),
        }
    }
}

/// Steps used to find `dt` when it is not given.
const DT_PROBE_STEPS: usize = 1000;

/// Largest distance of a time stamp from the grid, in samples.
const GRID_TOLERANCE: f64 = 0.1;

/// Largest gap of missing samples in one place.
const MAX_GAP_SAMPLES: usize = 10_000_000;

/// How often (rows) the progress callback is called.
const PROGRESS_ROWS: u64 = 65_536;

struct Row {
    line: u64,
    t: f64,
    u: Option<f64>,
    y: Option<f64>,
}

/// Reads a CSV record with a header.
///
/// `dt_s` fixes the sample time (required without a time column); `total_bytes` (the
/// file's size, if known) sizes the columns once from the first rows' length, so that they
/// never grow by doubling (a 10-million-row file then holds 160 MB, not up to 268);
/// `progress` is called with the bytes read so far every 65 536 rows and at the end.
///
/// # Errors
/// [`Error::BadRecord`] naming the line: no header, a column missing from it, a cell that
/// is not a number, a time stamp that is empty, off the sample grid or not increasing, a
/// gap too long, too many samples, or fewer than two rows;
/// [`Error::InvalidParameter`] for a bad `dt_s`.
pub fn read_csv<R: BufRead>(
    mut reader: R,
    columns: &CsvColumns,
    dt_s: Option<f64>,
    total_bytes: Option<u64>,
    progress: &mut dyn FnMut(u64),
) -> Result<MeasuredRecord> {
    if let Some(dt) = dt_s {
        crate::error::check_positive("dt_s", dt)?;
    }
    let mut buf = String::new();
    let mut line_no: u64 = 0;
    let mut bytes: u64 = 0;
    // The header.
    let (sep, idx) = loop {
        buf.clear();
        let n = read_line(&mut reader, &mut buf, line_no + 1)?;
        if n == 0 {
            return Err(Error::record(None, "the file has no header line"));
        }
        bytes += n as u64;
        line_no += 1;
        let text = buf.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let sep = [',', ';', '\t']
            .into_iter()
            .find(|c| text.contains(*c))
            .unwrap_or(',');
        let names: Vec<String> = text.split(sep).map(clean).map(str::to_owned).collect();
        let find = |name: &str, flag: &str| -> Result<usize> {
            names.iter().position(|n| n == name).ok_or_else(|| {
                Error::record(
                    Some(line_no),
                    format!(
                        "the header has no column `{name}` (columns: {}); name it with {flag}",
                        names.join(", ")
                    ),
                )
            })
        };
        let time = match &columns.time {
            Some(t) if dt_s.is_none() || names.iter().any(|n| n == t) => Some(find(
                t,
                "--time-column (or give --dt for rows without time stamps)",
            )?),
            _ => None,
        };
        let u = find(&columns.input, "--input-column")?;
        let y = find(&columns.output, "--output-column")?;
        break (sep, [time, Some(u), Some(y)]);
    };
    let names = [
        columns.time.as_deref().unwrap_or("time"),
        columns.input.as_str(),
        columns.output.as_str(),
    ];
    let mut probe: Vec<Row> = Vec::with_capacity(DT_PROBE_STEPS + 1);
    let mut grid: Option<Grid> = None;
    let mut row_index: u64 = 0;
    loop {
        buf.clear();
        let n = read_line(&mut reader, &mut buf, line_no + 1)?;
        if n == 0 {
            break;
        }
        bytes += n as u64;
        line_no += 1;
        let text = buf.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let cells = parse_row(text, sep, &idx, line_no, &names)?;
        let t = match cells[0] {
            Some(t) => t,
            None if idx[0].is_none() => row_index as f64 * dt_s.unwrap_or(1.0),
            None => {
                return Err(Error::record(
                    Some(line_no),
                    format!(
                        "`{}` is empty or not finite: every row needs a time stamp",
                        names[0]
                    ),
                ));
            }
        };
        row_index += 1;
        let row = Row {
            line: line_no,
            t,
            u: cells[1],
            y: cells[2],
        };
        match &mut grid {
            Some(g) => g.push(row)?,
            None => {
                probe.push(row);
                if probe.len() > DT_PROBE_STEPS {
                    let mut g = Grid::start(std::mem::take(&mut probe), dt_s, &names)?;
                    if let Some(total) = total_bytes {
                        // Rows so far over bytes so far, 2 % and a thousand rows of margin.
                        let rows =
                            (total as f64 / bytes as f64 * row_index as f64 * 1.02) as usize + 1000;
                        g.reserve(rows.min(MAX_SAMPLES));
                    }
                    grid = Some(g);
                }
            }
        }
        if row_index.is_multiple_of(PROGRESS_ROWS) {
            progress(bytes);
        }
    }
    progress(bytes);
    let g = match grid {
        Some(g) => g,
        None => Grid::start(probe, dt_s, &names)?,
    };
    Ok(g.finish(row_index))
}

/// `read_line` with the I/O error (or invalid UTF-8) named by line.
fn read_line<R: BufRead>(reader: &mut R, buf: &mut String, line: u64) -> Result<usize> {
    reader
        .read_line(buf)
        .map_err(|e| Error::record(Some(line), format!("cannot be read: {e}")))
}

fn clean(s: &str) -> &str {
    s.trim().trim_matches('"').trim()
}

/// The three wanted cells of a row: `None` for an empty or non-finite one.
fn parse_row(
    text: &str,
    sep: char,
    idx: &[Option<usize>; 3],
    line: u64,
    names: &[&str; 3],
) -> Result<[Option<f64>; 3]> {
    let mut out = [None; 3];
    let mut found = [false; 3];
    for (i, cell) in text.split(sep).enumerate() {
        for j in 0..3 {
            if idx[j] == Some(i) {
                found[j] = true;
                let c = clean(cell);
                if c.is_empty() {
                    continue;
                }
                let v: f64 = c.parse().map_err(|_| {
                    Error::record(
                        Some(line),
                        format!("`{}` = \"{c}\" is not a number", names[j]),
                    )
                })?;
                out[j] = v.is_finite().then_some(v);
            }
        }
    }
    for j in 0..3 {
        if idx[j].is_some() && !found[j] {
            return Err(Error::record(
                Some(line),
                format!(
                    "the row has no `{}` cell (fewer cells than the header)",
                    names[j]
                ),
            ));
        }
    }
    Ok(out)
}

/// The uniform grid being filled.
struct Grid {
    dt_s: f64,
    t0_s: f64,
    last: Option<(u64, f64, usize)>,
    rec: MeasuredRecord,
    nan_rows: u64,
    first_nan_line: Option<u64>,
    gaps: u64,
    first_gap_line: Option<u64>,
    time_name: String,
}

impl Grid {
    fn start(probe: Vec<Row>, dt_s: Option<f64>, names: &[&str; 3]) -> Result<Self> {
        if probe.len() < 2 {
            return Err(Error::record(
                None,
                format!(
                    "the record has {} row(s): at least 2 are needed",
                    probe.len()
                ),
            ));
        }
        let dt = match dt_s {
            Some(dt) => dt,
            None => {
                let mut steps: Vec<f64> = probe.windows(2).map(|w| w[1].t - w[0].t).collect();
                steps.sort_by(f64::total_cmp);
                // Snapped to nine significant digits: the steps of printed time stamps
                // carry the rounding of their decimal text.
                let dt = steps[steps.len() / 2];
                let dt = format!("{dt:.8e}").parse::<f64>().unwrap_or(dt);
                if !(dt.is_finite() && dt > 0.0) {
                    return Err(Error::record(
                        Some(probe[1].line),
                        format!(
                            "the median step of `{}` over the first rows is {dt} s: the time \
                             stamps must increase (or give --dt)",
                            names[0]
                        ),
                    ));
                }
                dt
            }
        };
        let mut g = Self {
            dt_s: dt,
            t0_s: probe[0].t,
            last: None,
            rec: MeasuredRecord {
                dt_s: dt,
                t0_s: probe[0].t,
                torque_nm: Vec::new(),
                rate_rad_s: Vec::new(),
                line_marks: Vec::new(),
                missing: Vec::new(),
                rows: 0,
                notes: Vec::new(),
            },
            nan_rows: 0,
            first_nan_line: None,
            gaps: 0,
            first_gap_line: None,
            time_name: names[0].to_owned(),
        };
        for row in probe {
            g.push(row)?;
        }
        Ok(g)
    }

    fn reserve(&mut self, samples: usize) {
        let more = samples.saturating_sub(self.rec.torque_nm.len());
        self.rec.torque_nm.reserve_exact(more);
        self.rec.rate_rad_s.reserve_exact(more);
    }

    fn push(&mut self, row: Row) -> Result<()> {
        let pos = (row.t - self.t0_s) / self.dt_s;
        let k = pos.round();
        if (pos - k).abs() > GRID_TOLERANCE {
            return Err(Error::record(
                Some(row.line),
                format!(
                    "{} = {} s is off the sample grid t0 + k·dt (t0 = {} s, dt = {} s) by {:.3} \
                     dt: uneven time stamps are refused, not resampled; resample the record to \
                     a uniform grid first (or give the drive's --dt)",
                    self.time_name,
                    row.t,
                    self.t0_s,
                    self.dt_s,
                    pos - k
                ),
            ));
        }
        let k = k as i64;
        let next = self.last.map_or(0, |(_, _, n)| n);
        if let Some((line, t, _)) = self.last
            && k < next as i64
        {
            return Err(Error::record(
                Some(row.line),
                format!(
                    "{} = {} s does not increase (line {line} was at {t} s): the rows must be \
                     in time order, one per sample",
                    self.time_name, row.t
                ),
            ));
        }
        if k < 0 {
            return Err(Error::record(
                Some(row.line),
                format!(
                    "{} = {} s is before the first row's {} s",
                    self.time_name, row.t, self.t0_s
                ),
            ));
        }
        let k = k as usize;
        if k >= MAX_SAMPLES {
            return Err(Error::record(
                Some(row.line),
                format!("the record reaches sample {k}; at most {MAX_SAMPLES} samples are read"),
            ));
        }
        if k > next {
            let gap = k - next;
            if gap > MAX_GAP_SAMPLES {
                return Err(Error::record(
                    Some(row.line),
                    format!(
                        "a gap of {gap} samples ({} s) before this row: at most \
                         {MAX_GAP_SAMPLES} missing samples in one place",
                        gap as f64 * self.dt_s
                    ),
                ));
            }
            self.gaps += 1;
            self.first_gap_line.get_or_insert(row.line);
            self.rec.torque_nm.resize(k, 0.0);
            self.rec.rate_rad_s.resize(k, 0.0);
            self.rec.mark_missing(next..k);
        }
        if k != next || self.rec.line_marks.is_empty() {
            self.rec.line_marks.push((k, row.line));
        } else if let Some(&(s, l)) = self.rec.line_marks.last()
            && l + (k - s) as u64 != row.line
        {
            self.rec.line_marks.push((k, row.line));
        }
        match (row.u, row.y) {
            (Some(u), Some(y)) => {
                self.rec.torque_nm.push(u);
                self.rec.rate_rad_s.push(y);
            }
            _ => {
                self.nan_rows += 1;
                self.first_nan_line.get_or_insert(row.line);
                self.rec.torque_nm.push(0.0);
                self.rec.rate_rad_s.push(0.0);
                self.rec.mark_missing(k..k + 1);
            }
        }
        self.last = Some((row.line, row.t, k + 1));
        Ok(())
    }

    fn finish(mut self, rows: u64) -> MeasuredRecord {
        self.rec.rows = rows;
        if self.nan_rows > 0 {
            self.rec.notes.push(format!(
                "{} row(s) with an empty or non-finite torque or rate (the first at line {}) \
                 are missing samples: the periods or windows that touch them are left out",
                self.nan_rows,
                self.first_nan_line.unwrap_or(0)
            ));
        }
        if self.gaps > 0 {
            let gap_samples = self.rec.missing_samples() as u64 - self.nan_rows;
            self.rec.notes.push(format!(
                "{} gap(s) in the time stamps, {gap_samples} missing sample(s) (the first \
                 before line {}): the periods or windows that touch them are left out",
                self.gaps,
                self.first_gap_line.unwrap_or(0)
            ));
        }
        self.rec
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<MeasuredRecord> {
        read_csv(
            text.as_bytes(),
            &CsvColumns::default(),
            None,
            None,
            &mut |_| {},
        )
    }

    #[test]
    fn reads_a_uniform_record_with_comments() {
        let r = read("# made by hand\ntime_s,torque_nm,hub_rate_rad_s\n0,1,2\n0.5,3,4\n1.0,5,6\n")
            .expect("record");
        assert_eq!(r.dt_s, 0.5);
        assert_eq!(r.torque_nm, vec![1.0, 3.0, 5.0]);
        assert_eq!(r.rate_rad_s, vec![2.0, 4.0, 6.0]);
        assert!(r.missing.is_empty());
        assert_eq!(r.line_of(2), 5);
    }

    #[test]
    fn a_gap_and_a_nan_row_are_missing_samples() {
        let r = read("time_s,torque_nm,hub_rate_rad_s\n0,1,1\n1,1,1\n4,1,1\n5,NaN,1\n6,1,1\n")
            .expect("record");
        assert_eq!(r.len(), 7);
        assert_eq!(r.missing, vec![2..4, 5..6]);
        assert_eq!(r.line_of(4), 4);
        assert_eq!(r.line_of(5), 5);
        assert_eq!(
            r.notes,
            vec![
                "1 row(s) with an empty or non-finite torque or rate (the first at line 5) are \
                 missing samples: the periods or windows that touch them are left out",
                "1 gap(s) in the time stamps, 2 missing sample(s) (the first before line 4): \
                 the periods or windows that touch them are left out"
            ]
        );
    }

    #[test]
    fn bad_rows_are_refused_by_line() {
        let cases = [
            (
                "time_s,torque_nm\n0,1\n",
                "line 1: the header has no column `hub_rate_rad_s` (columns: time_s, \
                 torque_nm); name it with --output-column",
            ),
            (
                "time_s,torque_nm,hub_rate_rad_s\n0,1,1\n1,x,1\n",
                "line 3: `torque_nm` = \"x\" is not a number",
            ),
            (
                "time_s,torque_nm,hub_rate_rad_s\n0,1,1\n1,1,1\n2,1,1\n3.4,1,1\n",
                "line 5: time_s = 3.4 s is off the sample grid t0 + k·dt (t0 = 0 s, dt = 1 s) \
                 by 0.400 dt: uneven time stamps are refused, not resampled; resample the \
                 record to a uniform grid first (or give the drive's --dt)",
            ),
            (
                "time_s,torque_nm,hub_rate_rad_s\n0,1,1\n1,1,1\n2,1,1\n1,1,1\n",
                "line 5: time_s = 1 s does not increase (line 4 was at 2 s): the rows must be \
                 in time order, one per sample",
            ),
            (
                "time_s,torque_nm,hub_rate_rad_s\n0,1,1\n,1,1\n",
                "line 3: `time_s` is empty or not finite: every row needs a time stamp",
            ),
            (
                "time_s,torque_nm,hub_rate_rad_s\n0,1,1\n",
                "the record has 1 row(s): at least 2 are needed",
            ),
        ];
        for (text, msg) in cases {
            let e = read(text).expect_err(text);
            assert_eq!(e.to_string(), msg, "{text}");
        }
    }

    #[test]
    fn rows_without_time_stamps_take_the_given_dt() {
        let r = read_csv(
            "torque_nm;hub_rate_rad_s\n1;2\n3;4\n".as_bytes(),
            &CsvColumns::default(),
            Some(0.01),
            None,
            &mut |_| {},
        )
        .expect("record");
        assert_eq!(r.dt_s, 0.01);
        assert_eq!(r.len(), 2);
    }
}
