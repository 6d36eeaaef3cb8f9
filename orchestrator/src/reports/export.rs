//! `orchestrator export RUN.mcap`: every channel of a run log as a table (CSV or Apache
//! Parquet), for pandas, polars, MATLAB or a spreadsheet without an MCAP reader.
//!
//! One table per channel, one row per message, in log order. A record's fields become columns
//! in the order the record holds them; an array field becomes one column per entry, numbered
//! from 1 (`damper_force_applied_n_1` … `_4`), and an object field one column per key
//! (`energy_residual_front-left`). The field names already carry their unit (`_n`, `_m`,
//! `_m_per_s2`), so the columns do too. Every table has the record's `step` and `t_s` where the
//! record has them, which join the tables. `columns.csv` gives each column's table, type and the
//! description of its field from the channel's JSON schema; `metadata.csv` every metadata
//! record of the log (run, participants, outcome).
//!
//! The log is read once, chunk by chunk (memory does not grow with the log); each table is
//! written under a `.partial` name and renamed when complete, so a failed export leaves no
//! half-written table and the earlier ones untouched.

use super::run::{ReportError, for_each_message, log_err, open_log, read_at, summary_of};
use cosim::outfile::Reserved;
use serde::de::{DeserializeSeed, Deserializer, MapAccess, SeqAccess, Visitor};
use std::collections::{BTreeMap, HashSet};
use std::fmt;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The table format of [`export`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Comma-separated values with a header line (RFC 4180), numbers in shortest round-trip
    /// form; an absent value is an empty field.
    Csv,
    /// Apache Parquet: one file per table, typed columns (int64, double, boolean, UTF-8 string,
    /// all nullable), zstd-compressed, row groups of 65 536 rows.
    Parquet,
}

impl Format {
    fn extension(self) -> &'static str {
        match self {
            Format::Csv => "csv",
            Format::Parquet => "parquet",
        }
    }
}

/// What [`export`] wrote for one channel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Table {
    pub topic: String,
    pub file: PathBuf,
    pub rows: u64,
    pub columns: usize,
}

/// Why a log could not be exported; each names the file (and the topic, record and column
/// where one is at fault).
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(transparent)]
    Log(#[from] ReportError),
    #[error("--topics: `{topic}` is not a channel of {file}; it has {available}{suggestion}")]
    UnknownTopic {
        topic: String,
        file: String,
        available: String,
        suggestion: String,
    },
    #[error("{}: cannot write: {message}", file.display())]
    Write { file: PathBuf, message: String },
}

/// Rows per Parquet row group (and per write of a column).
const ROW_GROUP: usize = 1 << 16;

/// Exports the channels `topics` of the run log `log` (all when empty; `vehicle` and `/vehicle`
/// name the same channel) into the directory `out` as `format` tables, plus `columns.csv` and
/// `metadata.csv`.
pub fn export(
    log: &Path,
    topics: &[String],
    format: Format,
    out: &Path,
) -> Result<Vec<Table>, ExportError> {
    let mut file = open_log(log)?;
    let summary = summary_of(log, &mut file)?;
    let channels: BTreeMap<&str, &mcap::Channel> = summary
        .channels
        .values()
        .map(|c| (c.topic.as_str(), &**c))
        .collect();
    let mut wanted: Vec<&str> = Vec::new();
    for t in topics {
        if t.trim().is_empty() {
            return Err(ExportError::UnknownTopic {
                topic: t.clone(),
                file: log.display().to_string(),
                available: channels.keys().copied().collect::<Vec<_>>().join(", "),
                suggestion: "; the name is empty: leave --topics out to export every channel"
                    .into(),
            });
        }
        let topic = if t.starts_with('/') {
            t.clone()
        } else {
            format!("/{t}")
        };
        match channels.get_key_value(topic.as_str()) {
            Some((k, _)) => {
                if !wanted.contains(k) {
                    wanted.push(k)
                }
            }
            None => {
                return Err(ExportError::UnknownTopic {
                    suggestion: crate::scenario::did_you_mean(&topic, channels.keys().copied()),
                    topic: t.clone(),
                    file: log.display().to_string(),
                    available: channels.keys().copied().collect::<Vec<_>>().join(", "),
                });
            }
        }
    }
    if wanted.is_empty() {
        wanted = channels.keys().copied().collect();
    }
    std::fs::create_dir_all(out).map_err(|e| ExportError::Write {
        file: out.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut names = HashSet::new();
    let mut sinks: BTreeMap<String, Sink> = BTreeMap::new();
    for topic in &wanted {
        let channel = channels[topic];
        let name = table_name(topic);
        if !names.insert(name.clone()) {
            return Err(ExportError::Write {
                file: out.join(&name),
                message: format!("two channels map to the table `{name}` ({topic} is the second)"),
            });
        }
        let path = out.join(format!("{name}.{}", format.extension()));
        let reserved = Reserved::reserve(&path, true).map_err(|e| ExportError::Write {
            file: path.clone(),
            message: e.to_string(),
        })?;
        sinks.insert(
            (*topic).to_string(),
            Sink {
                topic: (*topic).to_string(),
                descriptions: field_descriptions(channel),
                format,
                reserved: Some(reserved),
                columns: Vec::new(),
                rows: 0,
                writer: None,
                buffers: Vec::new(),
            },
        );
    }
    let result = (|| {
        let mut cells = Vec::new();
        let selected: HashSet<String> = sinks.keys().cloned().collect();
        for_each_message(
            log,
            &mut file,
            &summary,
            |t| selected.contains(t),
            |topic, data| {
                let sink = sinks.get_mut(topic).expect("filtered by topic");
                sink.push(data, &mut cells).map_err(|e| match e {
                    SinkError::Record(message) => {
                        log_err(log, format!("{topic}, record {}: {message}", sink.rows + 1))
                    }
                    SinkError::Write(message) => ReportError::Write {
                        file: sink.partial().display().to_string(),
                        message,
                    },
                })
            },
        )
        .map_err(|e| match e {
            // A table that cannot be written is not bad input (exit 1, not 2).
            ReportError::Write { file, message } => ExportError::Write {
                file: file.into(),
                message,
            },
            e => ExportError::Log(e),
        })?;
        let mut tables = Vec::new();
        for sink in sinks.values_mut() {
            tables.push(sink.finish()?);
        }
        Ok::<_, ExportError>(tables)
    })();
    let tables = match result {
        Ok(t) => t,
        Err(e) => {
            for sink in sinks.values_mut() {
                if let Some(r) = sink.reserved.take() {
                    r.abandon();
                }
            }
            return Err(e);
        }
    };
    write_columns(out, &sinks)?;
    write_metadata(log, &mut file, &summary, out)?;
    Ok(tables)
}

/// `/damper/front_left` → `damper_front_left`.
fn table_name(topic: &str) -> String {
    let name: String = topic
        .trim_start_matches('/')
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if name.is_empty() {
        "root".to_string()
    } else {
        name
    }
}

/// The `description` of each top-level field of a channel's JSON schema (empty where the
/// schema has none or is not JSON Schema).
fn field_descriptions(channel: &mcap::Channel) -> BTreeMap<String, String> {
    let Some(schema) = channel.schema.as_ref() else {
        return BTreeMap::new();
    };
    if schema.encoding != "jsonschema" {
        return BTreeMap::new();
    }
    let Ok(v) = serde_json::from_slice::<serde_json::Value>(&schema.data) else {
        return BTreeMap::new();
    };
    v.get("properties")
        .and_then(|p| p.as_object())
        .map(|p| {
            p.iter()
                .filter_map(|(k, f)| {
                    let d = f.get("description")?.as_str()?;
                    Some((
                        k.clone(),
                        d.split_whitespace().collect::<Vec<_>>().join(" "),
                    ))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The type of a column, from the first record that holds a value there.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    Int,
    Float,
    Bool,
    Text,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Int => "int64",
            Kind::Float => "double",
            Kind::Bool => "boolean",
            Kind::Text => "string",
        }
    }
}

#[derive(Debug, Clone)]
pub(super) struct Column {
    pub(super) name: String,
    /// The record's top-level field the column comes from.
    pub(super) field: String,
    pub(super) kind: Kind,
}

/// One value of a flattened record.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Cell {
    Null,
    Int(i64),
    Float(f64),
    Bool(bool),
    Text(String),
}

impl Cell {
    fn kind(&self) -> Option<Kind> {
        match self {
            Cell::Null => None,
            Cell::Int(_) => Some(Kind::Int),
            Cell::Float(_) => Some(Kind::Float),
            Cell::Bool(_) => Some(Kind::Bool),
            Cell::Text(_) => Some(Kind::Text),
        }
    }
}

/// Flattens one JSON record into `cells`, in the record's own field order (serde_json's `Value`
/// would sort the keys). The first record of a table defines its columns (`learn`); every later
/// one must have the same columns in the same order, with values of the same type (an integer
/// is accepted in a double column; null anywhere).
struct Flattener<'a> {
    columns: &'a mut Vec<Column>,
    learn: bool,
    cells: &'a mut Vec<Cell>,
    name: String,
    field: String,
    depth: usize,
    error: Option<String>,
}

impl Flattener<'_> {
    fn leaf(&mut self, cell: Cell) {
        if self.error.is_some() {
            return;
        }
        let i = self.cells.len();
        if self.learn {
            self.columns.push(Column {
                name: self.name.clone(),
                field: self.field.clone(),
                kind: cell.kind().unwrap_or(Kind::Float),
            });
            self.cells.push(cell);
            return;
        }
        let Some(col) = self.columns.get(i) else {
            self.error = Some(format!(
                "`{}` is not a column of this table (its first record has {} columns)",
                self.name,
                self.columns.len()
            ));
            return;
        };
        if col.name != self.name {
            self.error = Some(format!(
                "column {} is `{}`, the first record has `{}` there",
                i + 1,
                self.name,
                col.name
            ));
            return;
        }
        let cell = match (col.kind, cell) {
            (Kind::Float, Cell::Int(v)) => Cell::Float(v as f64),
            (k, c) if c.kind().is_none_or(|ck| ck == k) => c,
            (k, c) => {
                self.error = Some(format!(
                    "`{}` holds a {} where the first record has a {}",
                    self.name,
                    c.kind().map_or("null", Kind::name),
                    k.name()
                ));
                return;
            }
        };
        self.cells.push(cell);
    }
}

/// Flattens the JSON record `data` into `cells` (cleared first). `learn`: the record defines
/// `columns` (appended); otherwise it must match them (see [`Flattener`]).
pub(super) fn flatten_record(
    data: &[u8],
    columns: &mut Vec<Column>,
    learn: bool,
    cells: &mut Vec<Cell>,
) -> Result<(), String> {
    cells.clear();
    let mut fl = Flattener {
        columns,
        learn,
        cells,
        name: String::new(),
        field: String::new(),
        depth: 0,
        error: None,
    };
    let mut de = serde_json::Deserializer::from_slice(data);
    Node(&mut fl)
        .deserialize(&mut de)
        .and_then(|()| de.end())
        .map_err(|e| format!("not JSON: {e}"))?;
    match fl.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct Node<'f, 'a>(&'f mut Flattener<'a>);

impl<'de> DeserializeSeed<'de> for Node<'_, '_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

/// The top-level field of a record that documents it and is no data: the metrics record's
/// units and definitions (`orchestrator::observers::metrics_file::MetricsFile::meta`), left out
/// of the flattened columns.
const META_FIELD: &str = "meta";

/// Appends a map key to the current column name (and sets the field at the top level); `false`
/// for the top-level [`META_FIELD`], whose value is then skipped.
struct Key<'f, 'a>(&'f mut Flattener<'a>);

impl<'de> DeserializeSeed<'de> for Key<'_, '_> {
    type Value = bool;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<bool, D::Error> {
        d.deserialize_str(self)
    }
}

impl<'de> Visitor<'de> for Key<'_, '_> {
    type Value = bool;
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a field name")
    }
    fn visit_str<E: serde::de::Error>(self, k: &str) -> Result<bool, E> {
        let fl = self.0;
        if fl.depth == 1 {
            if k == META_FIELD {
                return Ok(false);
            }
            fl.field.clear();
            fl.field.push_str(k);
        }
        if !fl.name.is_empty() {
            fl.name.push('_');
        }
        fl.name.push_str(k);
        Ok(true)
    }
}

impl<'de> Visitor<'de> for Node<'_, '_> {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a JSON value")
    }
    fn visit_bool<E>(self, v: bool) -> Result<(), E> {
        self.0.leaf(Cell::Bool(v));
        Ok(())
    }
    fn visit_i64<E>(self, v: i64) -> Result<(), E> {
        self.0.leaf(Cell::Int(v));
        Ok(())
    }
    fn visit_u64<E>(self, v: u64) -> Result<(), E> {
        self.0
            .leaf(i64::try_from(v).map_or(Cell::Float(v as f64), Cell::Int));
        Ok(())
    }
    fn visit_f64<E>(self, v: f64) -> Result<(), E> {
        self.0.leaf(Cell::Float(v));
        Ok(())
    }
    fn visit_str<E>(self, v: &str) -> Result<(), E> {
        self.0.leaf(Cell::Text(v.to_string()));
        Ok(())
    }
    fn visit_unit<E>(self) -> Result<(), E> {
        self.0.leaf(Cell::Null);
        Ok(())
    }
    fn visit_none<E>(self) -> Result<(), E> {
        self.0.leaf(Cell::Null);
        Ok(())
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut s: A) -> Result<(), A::Error> {
        let fl = self.0;
        let at = fl.name.len();
        for i in 1.. {
            if !fl.name.is_empty() {
                fl.name.push('_');
            }
            fl.name.push_str(itoa::Buffer::new().format(i));
            fl.depth += 1;
            let more = s.next_element_seed(Node(fl))?.is_some();
            fl.depth -= 1;
            fl.name.truncate(at);
            if !more {
                break;
            }
        }
        Ok(())
    }
    fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<(), A::Error> {
        let fl = self.0;
        let at = fl.name.len();
        fl.depth += 1;
        while let Some(data) = m.next_key_seed(Key(fl))? {
            if data {
                m.next_value_seed(Node(fl))?;
            } else {
                m.next_value::<serde::de::IgnoredAny>()?;
            }
            fl.name.truncate(at);
        }
        fl.depth -= 1;
        Ok(())
    }
}

enum SinkError {
    /// The record does not fit the table (or is not JSON).
    Record(String),
    /// The table file could not be written.
    Write(String),
}

/// The Parquet column buffers of one row group.
enum Buffer {
    Int(Vec<i64>),
    Float(Vec<f64>),
    Bool(Vec<bool>),
    Text(Vec<parquet::data_type::ByteArray>),
}

enum Writer {
    Csv(Box<csv::Writer<BufWriter<std::fs::File>>>),
    Parquet(Box<parquet::file::writer::SerializedFileWriter<BufWriter<std::fs::File>>>),
}

struct Sink {
    topic: String,
    descriptions: BTreeMap<String, String>,
    format: Format,
    reserved: Option<Reserved>,
    columns: Vec<Column>,
    rows: u64,
    writer: Option<Writer>,
    /// Parquet: per column, the values and definition levels (1 present, 0 null) of the rows
    /// not yet written.
    buffers: Vec<(Buffer, Vec<i16>)>,
}

impl Sink {
    fn partial(&self) -> PathBuf {
        self.reserved
            .as_ref()
            .map(|r| r.partial.clone())
            .unwrap_or_default()
    }

    fn push(&mut self, data: &[u8], cells: &mut Vec<Cell>) -> Result<(), SinkError> {
        let learn = self.rows == 0;
        flatten_record(data, &mut self.columns, learn, cells).map_err(SinkError::Record)?;
        if learn {
            let mut seen = HashSet::new();
            if let Some(dup) = self.columns.iter().find(|c| !seen.insert(c.name.as_str())) {
                return Err(SinkError::Record(format!(
                    "two fields flatten to the column `{}`",
                    dup.name
                )));
            }
            if self.columns.is_empty() {
                return Err(SinkError::Record("a record without fields".to_string()));
            }
            self.open()?;
        } else if cells.len() != self.columns.len() {
            return Err(SinkError::Record(format!(
                "{} values, the first record has {} columns",
                cells.len(),
                self.columns.len()
            )));
        }
        self.rows += 1;
        match self.writer.as_mut().expect("opened with the first record") {
            Writer::Csv(w) => write_csv_row(w, cells).map_err(|e| SinkError::Write(e.to_string())),
            Writer::Parquet(_) => {
                for (cell, (buf, def)) in cells.drain(..).zip(&mut self.buffers) {
                    def.push(i16::from(cell != Cell::Null));
                    match (buf, cell) {
                        (_, Cell::Null) => {}
                        (Buffer::Int(b), Cell::Int(v)) => b.push(v),
                        (Buffer::Float(b), Cell::Float(v)) => b.push(v),
                        (Buffer::Bool(b), Cell::Bool(v)) => b.push(v),
                        (Buffer::Text(b), Cell::Text(v)) => b.push(v.into_bytes().into()),
                        _ => unreachable!("the flattener checks every value's type"),
                    }
                }
                if self
                    .buffers
                    .first()
                    .is_some_and(|(_, d)| d.len() >= ROW_GROUP)
                {
                    self.flush_row_group()?;
                }
                Ok(())
            }
        }
    }

    /// Opens the table's writer once the first record has given its columns.
    fn open(&mut self) -> Result<(), SinkError> {
        let reserved = self.reserved.as_ref().expect("reserved until finished");
        let file = reserved
            .file()
            .try_clone()
            .map_err(|e| SinkError::Write(e.to_string()))?;
        let out = BufWriter::with_capacity(1 << 20, file);
        self.writer = Some(match self.format {
            Format::Csv => {
                let mut w = csv::Writer::from_writer(out);
                w.write_record(self.columns.iter().map(|c| c.name.as_str()))
                    .map_err(|e| SinkError::Write(e.to_string()))?;
                Writer::Csv(Box::new(w))
            }
            Format::Parquet => {
                use parquet::basic::{
                    Compression, LogicalType, Repetition, Type as Physical, ZstdLevel,
                };
                use parquet::schema::types::Type;
                let err = |e: parquet::errors::ParquetError| SinkError::Write(e.to_string());
                let mut fields = Vec::new();
                for c in &self.columns {
                    let (physical, logical) = match c.kind {
                        Kind::Int => (Physical::INT64, None),
                        Kind::Float => (Physical::DOUBLE, None),
                        Kind::Bool => (Physical::BOOLEAN, None),
                        Kind::Text => (Physical::BYTE_ARRAY, Some(LogicalType::String)),
                    };
                    fields.push(Arc::new(
                        Type::primitive_type_builder(&c.name, physical)
                            .with_repetition(Repetition::OPTIONAL)
                            .with_logical_type(logical)
                            .build()
                            .map_err(err)?,
                    ));
                }
                let schema = Type::group_type_builder("schema")
                    .with_fields(fields)
                    .build()
                    .map_err(err)?;
                let props = parquet::file::properties::WriterProperties::builder()
                    .set_compression(Compression::ZSTD(ZstdLevel::try_new(3).map_err(err)?))
                    .set_created_by(format!(
                        "yawdamp orchestrator {}",
                        env!("CARGO_PKG_VERSION")
                    ))
                    .set_key_value_metadata(Some(vec![parquet::file::metadata::KeyValue::new(
                        "mcap_topic".to_string(),
                        self.topic.clone(),
                    )]))
                    .build();
                let w = parquet::file::writer::SerializedFileWriter::new(
                    out,
                    Arc::new(schema),
                    Arc::new(props),
                )
                .map_err(err)?;
                self.buffers = self
                    .columns
                    .iter()
                    .map(|c| {
                        let b = match c.kind {
                            Kind::Int => Buffer::Int(Vec::new()),
                            Kind::Float => Buffer::Float(Vec::new()),
                            Kind::Bool => Buffer::Bool(Vec::new()),
                            Kind::Text => Buffer::Text(Vec::new()),
                        };
                        (b, Vec::new())
                    })
                    .collect();
                Writer::Parquet(Box::new(w))
            }
        });
        Ok(())
    }

    fn flush_row_group(&mut self) -> Result<(), SinkError> {
        use parquet::data_type::{BoolType, ByteArrayType, DoubleType, Int64Type};
        let Some(Writer::Parquet(w)) = self.writer.as_mut() else {
            return Ok(());
        };
        if self.buffers.first().is_none_or(|(_, d)| d.is_empty()) {
            return Ok(());
        }
        let err = |e: parquet::errors::ParquetError| SinkError::Write(e.to_string());
        let mut rg = w.next_row_group().map_err(err)?;
        for (buf, def) in &mut self.buffers {
            let mut col = rg
                .next_column()
                .map_err(err)?
                .expect("one column writer per column of the schema");
            match buf {
                Buffer::Int(b) => col.typed::<Int64Type>().write_batch(b, Some(def), None),
                Buffer::Float(b) => col.typed::<DoubleType>().write_batch(b, Some(def), None),
                Buffer::Bool(b) => col.typed::<BoolType>().write_batch(b, Some(def), None),
                Buffer::Text(b) => col.typed::<ByteArrayType>().write_batch(b, Some(def), None),
            }
            .map_err(err)?;
            col.close().map_err(err)?;
            match buf {
                Buffer::Int(b) => b.clear(),
                Buffer::Float(b) => b.clear(),
                Buffer::Bool(b) => b.clear(),
                Buffer::Text(b) => b.clear(),
            }
            def.clear();
        }
        rg.close().map_err(err)?;
        Ok(())
    }

    /// Writes what is buffered, closes the file and renames it to its name.
    fn finish(&mut self) -> Result<Table, ExportError> {
        let partial = self.partial();
        let failed = |message: String| ExportError::Write {
            file: partial.clone(),
            message,
        };
        if self.writer.is_none() {
            // A channel without messages: the header of an empty table is unknown; an empty
            // CSV (pandas reads it as an empty frame only with arguments) is not written.
            if let Some(r) = self.reserved.take() {
                r.abandon();
            }
            return Ok(Table {
                topic: self.topic.clone(),
                file: PathBuf::new(),
                rows: 0,
                columns: 0,
            });
        }
        self.flush_row_group().map_err(|e| match e {
            SinkError::Record(m) | SinkError::Write(m) => failed(m),
        })?;
        match self.writer.take().expect("checked above") {
            Writer::Csv(mut w) => w.flush().map_err(|e| failed(e.to_string()))?,
            Writer::Parquet(w) => {
                let mut inner = w.into_inner().map_err(|e| failed(e.to_string()))?;
                inner.flush().map_err(|e| failed(e.to_string()))?;
            }
        }
        let r = self.reserved.take().expect("reserved until finished");
        let path = r.path.clone();
        r.commit().map_err(|e| failed(e.to_string()))?;
        Ok(Table {
            topic: self.topic.clone(),
            file: path,
            rows: self.rows,
            columns: self.columns.len(),
        })
    }
}

/// One record of cells, through the csv crate (RFC 4180 quoting); numbers in shortest
/// round-trip form, formatted without allocating.
fn write_csv_row<W: Write>(w: &mut csv::Writer<W>, cells: &[Cell]) -> csv::Result<()> {
    let mut ints = itoa::Buffer::new();
    let mut floats = zmij::Buffer::new();
    for c in cells {
        match c {
            Cell::Null => w.write_field(b"")?,
            Cell::Int(v) => w.write_field(ints.format(*v))?,
            // A non-finite value cannot be in a JSON record; were it, it is written as pandas
            // reads it (`NaN`, `inf`).
            Cell::Float(v) if !v.is_finite() => w.write_field(v.to_string())?,
            Cell::Float(v) => w.write_field(floats.format_finite(*v))?,
            Cell::Bool(v) => w.write_field(if *v { "true" } else { "false" })?,
            Cell::Text(s) => w.write_field(s)?,
        }
    }
    w.write_record(None::<&[u8]>)
}

/// Writes a small table (header and rows of text fields) in one piece.
fn write_small_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<(), ExportError> {
    let failed = |message: String| ExportError::Write {
        file: path.to_path_buf(),
        message,
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(|e| failed(e.to_string()))?;
    for r in rows {
        w.write_record(r).map_err(|e| failed(e.to_string()))?;
    }
    let text = w.into_inner().map_err(|e| failed(e.to_string()))?;
    cosim::outfile::write_atomic(path, &text).map_err(|e| failed(e.to_string()))
}

/// `columns.csv`: table, column, type, description of every exported column.
fn write_columns(out: &Path, sinks: &BTreeMap<String, Sink>) -> Result<(), ExportError> {
    let mut rows = Vec::new();
    for s in sinks.values() {
        let table = table_name(&s.topic);
        for c in &s.columns {
            let d = s.descriptions.get(&c.field).cloned().unwrap_or_default();
            rows.push(vec![
                table.clone(),
                c.name.clone(),
                c.kind.name().to_string(),
                d,
            ]);
        }
    }
    write_small_csv(
        &out.join("columns.csv"),
        &["table", "column", "type", "description"],
        &rows,
    )
}

/// `metadata.csv`: every metadata record of the log, one row per key.
fn write_metadata(
    log: &Path,
    file: &mut std::fs::File,
    summary: &mcap::Summary,
    out: &Path,
) -> Result<(), ExportError> {
    let mut rows = Vec::new();
    for idx in &summary.metadata_indexes {
        let bad = |e: &dyn fmt::Display| log_err(log, format!("metadata `{}`: {e}", idx.name));
        let bytes = read_at(file, idx.offset, idx.length).map_err(|e| bad(&e))?;
        let md = mcap::read::metadata(
            &bytes,
            &mcap::records::MetadataIndex {
                offset: 0,
                ..idx.clone()
            },
        )
        .map_err(|e| bad(&e))?;
        for (k, v) in md.metadata {
            rows.push(vec![md.name.clone(), k, v]);
        }
    }
    write_small_csv(
        &out.join("metadata.csv"),
        &["record", "key", "value"],
        &rows,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flatten(records: &[&str]) -> Result<(Vec<Column>, Vec<Vec<Cell>>), String> {
        let mut columns = Vec::new();
        let mut rows = Vec::new();
        for (i, r) in records.iter().enumerate() {
            let mut cells = Vec::new();
            let mut fl = Flattener {
                columns: &mut columns,
                learn: i == 0,
                cells: &mut cells,
                name: String::new(),
                field: String::new(),
                depth: 0,
                error: None,
            };
            let mut de = serde_json::Deserializer::from_str(r);
            Node(&mut fl)
                .deserialize(&mut de)
                .map_err(|e| e.to_string())?;
            if let Some(e) = fl.error {
                return Err(e);
            }
            rows.push(cells);
        }
        Ok((columns, rows))
    }

    #[test]
    fn records_flatten_in_field_order_with_arrays_numbered_from_one() {
        let (cols, rows) = flatten(&[
            r#"{"step":0,"t_s":0.001,"force_n":[1.5,-2.0],"res":{"front-left":0.1,"rear-left":null},"ok":true,"name":"c800"}"#,
            r#"{"step":1,"t_s":0.002,"force_n":[3,4.25],"res":{"front-left":0.2,"rear-left":0.3},"ok":false,"name":"fsd"}"#,
        ])
        .unwrap();
        let names: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "step",
                "t_s",
                "force_n_1",
                "force_n_2",
                "res_front-left",
                "res_rear-left",
                "ok",
                "name"
            ]
        );
        assert_eq!(cols[2].field, "force_n");
        assert_eq!(cols[5].field, "res");
        assert_eq!(cols[0].kind, Kind::Int);
        assert_eq!(
            cols[5].kind,
            Kind::Float,
            "a null first value makes a double column"
        );
        assert_eq!(
            rows[1][2],
            Cell::Float(3.0),
            "an integer in a double column is a double"
        );
        assert_eq!(rows[0][5], Cell::Null);
        assert_eq!(rows[1][7], Cell::Text("fsd".into()));
    }

    /// The metrics record's `meta` block (units and definitions, text) is no column; a `meta`
    /// below the top level is data like any other field.
    #[test]
    fn the_top_level_meta_block_is_left_out() {
        let (cols, rows) = flatten(&[
            r#"{"yq_max":{"wheelset-1":0.25},"meta":{"yq_max":{"unit":"1","keys":["wheelset-1"]}},"c":{"meta":2}}"#,
        ])
        .unwrap();
        let names: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(names, ["yq_max_wheelset-1", "c_meta"]);
        assert_eq!(rows[0].len(), 2);
    }

    #[test]
    fn a_record_of_another_shape_is_refused_naming_the_column() {
        let e = flatten(&[r#"{"a":[1.0,2.0]}"#, r#"{"a":[1.0,2.0,3.0]}"#]).unwrap_err();
        assert!(e.contains("`a_3` is not a column"), "{e}");
        let e = flatten(&[r#"{"a":1.0,"b":2.0}"#, r#"{"b":1.0,"a":2.0}"#]).unwrap_err();
        assert!(e.contains("column 1 is `b`"), "{e}");
        let e = flatten(&[r#"{"a":1.0}"#, r#"{"a":"x"}"#]).unwrap_err();
        assert!(
            e.contains("holds a string where the first record has a double"),
            "{e}"
        );
    }

    #[test]
    fn csv_rows_round_trip_numbers_and_quote_text() {
        let mut w = csv::Writer::from_writer(Vec::new());
        write_csv_row(
            &mut w,
            &[
                Cell::Int(-3),
                Cell::Float(0.1 + 0.2),
                Cell::Float(1e-300),
                Cell::Null,
                Cell::Text("a,\"b\"".into()),
                Cell::Bool(true),
            ],
        )
        .unwrap();
        let line = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(
            line,
            "-3,0.30000000000000004,1e-300,,\"a,\"\"b\"\"\",true\n"
        );
        let x: f64 = line.split(',').nth(1).unwrap().parse().unwrap();
        assert_eq!(x, 0.1 + 0.2, "shortest round-trip form");
    }

    #[test]
    fn topics_become_file_names() {
        assert_eq!(table_name("/damper/front_left"), "damper_front_left");
        assert_eq!(table_name("/run/status"), "run_status");
        assert_eq!(table_name("/"), "root");
    }
}
