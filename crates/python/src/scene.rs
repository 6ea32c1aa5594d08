//! `run_scene` and `read_log`: a scene file through the scenario crate's public API
//! (`LoadedScene`, `pipeline::run_scene`, `RunOptions`, `log::write`), and an MCAP log of a
//! run read back with the mcap crate. All the glue to the scenario layer and the log is in
//! this one file.
//!
//! ```text
//! run_scene(path, backend, log_path)
//!   LoadedScene::load_on ─ pipeline::run_scene (2 threads, every sample kept) ─ SceneRun
//!     ├─ JSON text: run --json's object ("mcap": the log written, or null)
//!     ├─ per run: t_s, r, r_filtered, y, u, d and the controller's signals (NumPy)
//!     └─ log_path: log::write (the MCAP of `flexarm report`, replayed from the SceneRun)
//! read_log(path)
//!   metadata records (scene, models, identification, design/…, metrics/…, expectations)
//!   + /loop/<controller>/<case> messages (protobuf or JSON flat records) → NumPy signals
//! ```

use std::collections::BTreeMap;
use std::path::PathBuf;

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use flexarm_plant::Backend;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::pipeline::{self, RunOptions, SceneRun};

use crate::guarded;

/// Threads of the runs (as `flexarm run`).
const THREADS: usize = 2;

/// Registers the functions of this module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_scene, m)?)?;
    m.add_function(wrap_pyfunction!(read_log, m)?)?;
    Ok(())
}

/// `error: a: b: c` as the command-line tool prints an error and its causes.
fn chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let text = s.to_string();
        if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
        source = s.source();
    }
    out
}

/// The samples of one run, as plain vectors.
struct RunSignals {
    controller: String,
    case: String,
    columns: Vec<(String, Vec<f64>)>,
}

fn run_signals(report: &SceneRun) -> Vec<RunSignals> {
    report
        .runs
        .iter()
        .map(|r| {
            let sim = &r.sim;
            let mut columns = vec![
                ("t_s".to_string(), sim.t_s.clone()),
                ("r".to_string(), sim.r.clone()),
                ("r_filtered".to_string(), r.r_filtered().to_vec()),
                ("y".to_string(), sim.y.clone()),
                ("u".to_string(), sim.u.clone()),
                ("d".to_string(), sim.d.clone()),
            ];
            for (name, values) in sim.signal_names.iter().zip(&sim.signals) {
                columns.push((format!("c_{name}"), values.clone()));
            }
            RunSignals {
                controller: r.controller.clone(),
                case: r.case.clone(),
                columns,
            }
        })
        .collect()
}

/// The identification experiment's record, when the scene ran one.
struct IdentRecord {
    dt_s: f64,
    torque_nm: Vec<f64>,
    rate_rad_s: Vec<f64>,
    period_samples: usize,
    transient_periods: usize,
    harmonics: Vec<usize>,
}

fn signals_list<'py>(py: Python<'py>, runs: Vec<RunSignals>) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for r in runs {
        let d = PyDict::new(py);
        d.set_item("controller", r.controller)?;
        d.set_item("case", r.case)?;
        let cols = PyDict::new(py);
        for (name, values) in r.columns {
            cols.set_item(name, PyArray1::from_vec(py, values))?;
        }
        d.set_item("signals", cols)?;
        out.append(d)?;
    }
    Ok(out)
}

/// Runs a scene file: see `flexarm.run_scene`. Returns `(json_text, runs, record)`.
#[pyfunction]
#[pyo3(signature = (path, backend, log_path=None))]
fn run_scene<'py>(
    py: Python<'py>,
    path: PathBuf,
    backend: Option<String>,
    log_path: Option<PathBuf>,
) -> PyResult<(String, Bound<'py, PyList>, Option<Bound<'py, PyDict>>)> {
    let (text, runs, record) = guarded(py, move || {
        let backend = backend
            .map(|b| {
                b.parse::<Backend>()
                    .map_err(|_| format!("backend = {b:?}: must be \"rapier\" or \"linear\""))
            })
            .transpose()?;
        let loaded = LoadedScene::load_on(&path, backend).map_err(|e| chain(&e))?;
        let options = RunOptions {
            backend,
            threads: THREADS,
            stop: None,
            progress: None,
            phase: None,
            log: None,
            external_dir: None,
            designs: &loaded.designs,
        };
        let report = pipeline::run_scene(&loaded.plan, &options)
            .map_err(|e| format!("{}: run failed: {}", path.display(), chain(&e)))?;
        let mcap = match &log_path {
            Some(p) => {
                let log =
                    flexarm_scenario::logging::write(p, &loaded, &report, None).map_err(|e| {
                        format!("{}: cannot write the log: {}", path.display(), chain(&e))
                    })?;
                serde_json::Value::String(log.path.display().to_string())
            }
            None => serde_json::Value::Null,
        };
        // `flexarm run --json`'s object (its `to_json`), from the same public functions.
        let json = serde_json::json!({
            "scene": path.display().to_string(),
            "backend": report.backend.as_str(),
            "identification": pipeline::identification_json(&report.ident),
            "designs": report.designs.iter().map(pipeline::design_json).collect::<Vec<_>>(),
            "runs": report.runs.iter().map(pipeline::run_json).collect::<Vec<_>>(),
            "expectations": report.expectations.iter().map(pipeline::expectation_json)
                .collect::<Vec<_>>(),
            "interrupted": report.interrupted,
            "mcap": mcap,
        });
        let text = serde_json::to_string(&json).map_err(|e| format!("JSON: {e}"))?;
        let record = report.ident.record.as_ref().map(|r| IdentRecord {
            dt_s: r.dt_s,
            torque_nm: r.torque_nm.clone(),
            rate_rad_s: r.rate_rad_s.clone(),
            period_samples: r.period_samples,
            transient_periods: r.transient_periods,
            harmonics: r.harmonics.clone(),
        });
        Ok((text, run_signals(&report), record))
    })?;
    let record = match record {
        Some(r) => {
            let d = PyDict::new(py);
            let n = r.torque_nm.len();
            let t: Vec<f64> = (0..n).map(|k| k as f64 * r.dt_s).collect();
            d.set_item("dt_s", r.dt_s)?;
            d.set_item("t_s", PyArray1::from_vec(py, t))?;
            d.set_item("torque_nm", PyArray1::from_vec(py, r.torque_nm))?;
            d.set_item("rate_rad_s", PyArray1::from_vec(py, r.rate_rad_s))?;
            d.set_item("period_samples", r.period_samples)?;
            d.set_item("transient_periods", r.transient_periods)?;
            d.set_item("harmonics", r.harmonics)?;
            Some(d)
        }
        None => None,
    };
    Ok((text, signals_list(py, runs)?, record))
}

/// What `read_log` found: the metadata records and the loop signals per topic.
struct LogContents {
    metadata: Vec<(String, BTreeMap<String, String>)>,
    topics: Vec<(String, Vec<String>, Vec<Vec<f64>>)>,
}

/// Reads an MCAP log of a scene run: see `flexarm.read_log`. Returns `(metadata, topics)`:
/// `metadata` maps each record's name to its flat string map (`run --json`'s objects with
/// dotted keys), `topics` maps every `/loop/…` topic to its columns.
#[pyfunction]
fn read_log<'py>(
    py: Python<'py>,
    path: PathBuf,
) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
    let contents = guarded(py, move || read_contents(&path))?;
    let metadata = PyDict::new(py);
    for (name, map) in contents.metadata {
        metadata.set_item(name, map)?;
    }
    let topics = PyDict::new(py);
    for (topic, fields, columns) in contents.topics {
        let cols = PyDict::new(py);
        for (f, values) in fields.into_iter().zip(columns) {
            cols.set_item(f, PyArray1::from_vec(py, values))?;
        }
        topics.set_item(topic, cols)?;
    }
    Ok((metadata, topics))
}

/// A topic being read: its field names and one column per field.
struct TopicColumns {
    fields: Vec<String>,
    columns: Vec<Vec<f64>>,
}

fn read_contents(path: &std::path::Path) -> Result<LogContents, String> {
    let bytes =
        std::fs::read(path).map_err(|e| format!("{}: cannot read the log: {e}", path.display()))?;
    let bad = |what: String| format!("{}: not a readable flexarm log: {what}", path.display());
    let mut metadata = Vec::new();
    for record in mcap::read::LinearReader::new(&bytes).map_err(|e| bad(e.to_string()))? {
        if let mcap::records::Record::Metadata(m) = record.map_err(|e| bad(e.to_string()))? {
            metadata.push((m.name, m.metadata));
        }
    }
    let mut topics: BTreeMap<String, TopicColumns> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).map_err(|e| bad(e.to_string()))? {
        let message = message.map_err(|e| bad(e.to_string()))?;
        let channel = &message.channel;
        if !channel.topic.starts_with("/loop/") {
            continue;
        }
        let entry = match topics.get_mut(&channel.topic) {
            Some(t) => t,
            None => {
                let fields = match &channel.schema {
                    Some(s) if s.encoding == "protobuf" => protobuf_fields(&s.data)
                        .map_err(|e| bad(format!("{}: schema: {e}", channel.topic)))?,
                    Some(s) if s.encoding == "jsonschema" => json_fields(&s.data)
                        .map_err(|e| bad(format!("{}: schema: {e}", channel.topic)))?,
                    _ => return Err(bad(format!("{}: no known schema", channel.topic))),
                };
                let columns = vec![Vec::new(); fields.len()];
                topics
                    .entry(channel.topic.clone())
                    .or_insert(TopicColumns { fields, columns })
            }
        };
        let values = match channel.message_encoding.as_str() {
            "protobuf" => decode_protobuf(&message.data, entry.fields.len()),
            "json" => decode_json(&message.data, &entry.fields),
            other => Err(format!("message encoding {other}")),
        }
        .map_err(|e| bad(format!("{}: {e}", channel.topic)))?;
        for (column, v) in entry.columns.iter_mut().zip(values) {
            column.push(v);
        }
    }
    Ok(LogContents {
        metadata,
        topics: topics
            .into_iter()
            .map(|(t, c)| (t, c.fields, c.columns))
            .collect(),
    })
}

/// Field names of a JSON schema's `properties`, in the order the writer lists them.
fn json_fields(schema: &[u8]) -> Result<Vec<String>, String> {
    let v: serde_json::Value = serde_json::from_slice(schema).map_err(|e| e.to_string())?;
    let props = v
        .get("properties")
        .and_then(|p| p.as_object())
        .ok_or("no properties")?;
    Ok(props.keys().cloned().collect())
}

fn decode_json(data: &[u8], fields: &[String]) -> Result<Vec<f64>, String> {
    let v: serde_json::Value = serde_json::from_slice(data).map_err(|e| e.to_string())?;
    fields
        .iter()
        .map(|f| {
            v.get(f)
                .and_then(serde_json::Value::as_f64)
                .ok_or_else(|| format!("field `{f}` missing or not a number"))
        })
        .collect()
}

/// A protobuf reader over one buffer: varints and length-delimited fields.
struct Wire<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Wire<'a> {
    fn varint(&mut self) -> Result<u64, String> {
        let mut v = 0u64;
        for shift in (0..64).step_by(7) {
            let b = *self.buf.get(self.pos).ok_or("truncated varint")?;
            self.pos += 1;
            v |= u64::from(b & 0x7f) << shift;
            if b & 0x80 == 0 {
                return Ok(v);
            }
        }
        Err("varint longer than 10 bytes".into())
    }

    fn bytes(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.pos.checked_add(n).ok_or("length overflow")?;
        let s = self.buf.get(self.pos..end).ok_or("truncated field")?;
        self.pos = end;
        Ok(s)
    }

    /// The next `(field, wire type, payload)`; varints carry their value in `payload`'s
    /// place as an empty slice and the number in the second return.
    fn field(&mut self) -> Result<(u64, u64, &'a [u8], u64), String> {
        let tag = self.varint()?;
        let (field, wire) = (tag >> 3, tag & 7);
        match wire {
            0 => Ok((field, wire, &[], self.varint()?)),
            1 => Ok((field, wire, self.bytes(8)?, 0)),
            2 => {
                let n = usize::try_from(self.varint()?).map_err(|e| e.to_string())?;
                Ok((field, wire, self.bytes(n)?, 0))
            }
            5 => Ok((field, wire, self.bytes(4)?, 0)),
            other => Err(format!("unsupported wire type {other}")),
        }
    }

    fn done(&self) -> bool {
        self.pos >= self.buf.len()
    }
}

/// The field names (by number) of the one message of a `FileDescriptorSet`:
/// set.file(1) → file.message_type(4) → message.field(2) → field.name(1), field.number(3).
fn protobuf_fields(set: &[u8]) -> Result<Vec<String>, String> {
    let mut fields: Vec<(u64, String)> = Vec::new();
    let mut set = Wire { buf: set, pos: 0 };
    while !set.done() {
        let (n, w, file, _) = set.field()?;
        if (n, w) != (1, 2) {
            continue;
        }
        let mut file = Wire { buf: file, pos: 0 };
        while !file.done() {
            let (n, w, message, _) = file.field()?;
            if (n, w) != (4, 2) {
                continue;
            }
            let mut message = Wire {
                buf: message,
                pos: 0,
            };
            while !message.done() {
                let (n, w, field, _) = message.field()?;
                if (n, w) != (2, 2) {
                    continue;
                }
                let (mut name, mut number) = (None, None);
                let mut field = Wire { buf: field, pos: 0 };
                while !field.done() {
                    match field.field()? {
                        (1, 2, s, _) => name = Some(String::from_utf8_lossy(s).into_owned()),
                        (3, 0, _, v) => number = Some(v),
                        _ => {}
                    }
                }
                if let (Some(name), Some(number)) = (name, number) {
                    fields.push((number, name));
                }
            }
        }
    }
    fields.sort_by_key(|f| f.0);
    if fields.iter().enumerate().any(|(i, f)| f.0 != i as u64 + 1) {
        return Err("field numbers are not 1, 2, 3, …".into());
    }
    Ok(fields.into_iter().map(|f| f.1).collect())
}

/// One flat record: `count` doubles, field `i + 1` wire type 1 (the writer's encoding).
fn decode_protobuf(data: &[u8], count: usize) -> Result<Vec<f64>, String> {
    let mut values = vec![f64::NAN; count];
    let mut w = Wire { buf: data, pos: 0 };
    while !w.done() {
        let (n, wire, payload, _) = w.field()?;
        let i = usize::try_from(n).map_err(|e| e.to_string())?;
        if wire != 1 || i == 0 || i > count {
            return Err(format!("unexpected field {n} (wire type {wire})"));
        }
        let bytes: [u8; 8] = payload.try_into().map_err(|_| "short double")?;
        values[i - 1] = f64::from_le_bytes(bytes);
    }
    Ok(values)
}
