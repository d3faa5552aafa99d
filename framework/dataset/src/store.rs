//! Parquet files of windows: one file per episode, one row per [`WindowRow`].
//!
//! A file is plain Parquet that pandas, pyarrow and polars open without custom code. Every column
//! is REQUIRED (no nulls), compressed with SNAPPY, in this order ([`column_names`] lists them):
//!
//! | column | Parquet type | pyarrow type | field of [`WindowRow`] |
//! | --- | --- | --- | --- |
//! | `episode`, `protocol`, `food` | BYTE_ARRAY (String) | `string` | same name |
//! | `seed` | INT64 (UINT_64) | `uint64` | `seed` |
//! | `index` | INT32 (UINT_32) | `uint32` | `index` |
//! | `t_start`, `t_end` | DOUBLE | `double` | same name |
//! | `skill` | BYTE_ARRAY (String) | `string` | `skill` |
//! | `skill_t` | DOUBLE | `double` | `skill_t` |
//! | `truth` | BYTE_ARRAY (String) | `string` | `truth` |
//! | `truth_fraction` | FLOAT | `float` | `truth_fraction` |
//! | `label` | BYTE_ARRAY (String) | `string` | `label` |
//! | `phi_x_cm`, `phi_z_cm`, `force_z`, `force_norm` | FLOAT | `float` | same name |
//! | `audio_rms_0` … `audio_rms_3` | FLOAT | `float` | `audio_rms[0]` … `audio_rms[3]` |
//! | `mic0.mfcc.0` … `wrench.t-0.tz` (832) | FLOAT | `float` | `features[0]` … `features[831]` |
//!
//! The feature columns are named by [`sous_features::layout::feature_name`], dots included: a
//! flat column whose name holds dots is an ordinary top-level column to parquet-rs (its
//! [`ColumnPath`] has one part), to pyarrow (`read_table(columns=[...])`, `filters`) and to
//! pandas (`df["mic0.mfcc.0"]`), so the names are kept as the feature layout spells them.
//!
//! The key-value metadata of the file holds the caller's `meta` (keys like `sous.window_s`).
//! Rows are written in row groups of at most [`ROW_GROUP_ROWS`] rows; the bytes depend only on
//! the inputs (no timestamps), so writing the same episode twice gives the same file.
//!
//! [`read_windows`] checks what it reads: a missing column, a column of another physical type, a
//! list column, a null, text that is not UTF-8 or a negative `seed`/`index` are
//! [`StoreError::Schema`] errors naming the file and the column. It accepts files that another
//! tool rewrote: extra columns are ignored, columns may come in any order, nullable columns are
//! read when they hold no null, and signed integers are read when they are not negative (what
//! `pandas.DataFrame.to_parquet` gives for a dataset it loaded and relabelled).

use std::collections::BTreeMap;
use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use parquet::basic::{
    Compression, ConvertedType, IntType, LogicalType, Repetition, Type as PhysicalType,
};
use parquet::column::reader::{ColumnReader, ColumnReaderImpl};
use parquet::column::writer::ColumnWriter;
use parquet::data_type::{ByteArray, DataType};
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::{ColumnDescriptor, ColumnPath, SchemaDescriptor, Type};
use sous_features::layout::feature_name;

use crate::window::{MICS, WindowRow};

/// Most rows in one row group of a written file.
pub const ROW_GROUP_ROWS: usize = 8192;

/// Rows read from a column at a time.
const READ_BATCH: usize = 4096;

/// What can go wrong storing or loading windows.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// A file or directory could not be read, written or renamed.
    #[error("{path}: {source}", path = path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// The file is not Parquet, is truncated, or could not be encoded as Parquet.
    #[error("{path}: not a readable Parquet file: {source}", path = path.display())]
    Parquet {
        /// The file.
        path: PathBuf,
        /// What the Parquet library said.
        source: ParquetError,
    },
    /// A column's data could not be decoded (a corrupt page).
    #[error("{path}: column `{column}` cannot be decoded: {source}", path = path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
        /// What the Parquet library said.
        source: ParquetError,
    },
    /// A column is missing or does not hold what the schema says.
    #[error("{path}: column `{column}` {problem}", path = path.display())]
    Schema {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
        /// What is wrong with it (`is missing`, `is DOUBLE, not FLOAT`, …).
        problem: String,
    },
    /// A row to write has a feature vector of the wrong length.
    #[error("row {row} has {got} features, a window has {}", WindowRow::FEATURES)]
    FeatureCount {
        /// The row's position in the rows given.
        row: usize,
        /// Its number of features.
        got: usize,
    },
    /// A dataset directory holds no Parquet file.
    #[error("{dir}: holds no *.parquet file", dir = dir.display())]
    NoFiles {
        /// The directory searched.
        dir: PathBuf,
    },
}

/// Every column of a file, in file order (see the table of the module's documentation).
pub fn column_names() -> Vec<String> {
    Field::all().map(Field::name).collect()
}

/// Writes `rows` and `meta` to the Parquet file `path`, atomically: the file is written to
/// `path.with_extension("parquet.tmp")` and renamed over `path` once complete, so a reader never
/// sees half a file. Every row must have [`WindowRow::FEATURES`] features.
pub fn write_windows(
    path: &Path,
    meta: &BTreeMap<String, String>,
    rows: &[WindowRow],
) -> Result<(), StoreError> {
    if let Some((row, r)) = rows
        .iter()
        .enumerate()
        .find(|(_, r)| r.features.len() != WindowRow::FEATURES)
    {
        return Err(StoreError::FeatureCount {
            row,
            got: r.features.len(),
        });
    }
    let bytes = encode(meta, rows).map_err(|source| StoreError::Parquet {
        path: path.to_path_buf(),
        source,
    })?;
    let tmp = path.with_extension("parquet.tmp");
    let written = write_synced(&tmp, &bytes).and_then(|()| fs::rename(&tmp, path));
    written.map_err(|source| {
        // Best effort: a stale temporary file is harmless, the error that matters is `source`.
        let _ = fs::remove_file(&tmp);
        StoreError::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// Reads a file written by [`write_windows`]: its key-value metadata (every key of the file,
/// including any a rewriting tool added, such as pyarrow's `ARROW:schema`; a key without value
/// reads as empty) and its rows, in file order.
pub fn read_windows(path: &Path) -> Result<(BTreeMap<String, String>, Vec<WindowRow>), StoreError> {
    let file = File::open(path).map_err(|source| StoreError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let parquet_err = |source| StoreError::Parquet {
        path: path.to_path_buf(),
        source,
    };
    let reader = SerializedFileReader::new(file).map_err(parquet_err)?;
    let metadata = reader.metadata().file_metadata();
    let meta = metadata
        .key_value_metadata()
        .into_iter()
        .flatten()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    let sources = Field::all()
        .map(|field| Source::locate(path, metadata.schema_descr(), field))
        .collect::<Result<Vec<_>, _>>()?;

    let mut rows = Vec::new();
    for g in 0..reader.num_row_groups() {
        let group = reader.get_row_group(g).map_err(parquet_err)?;
        let mut group_rows: Option<Vec<WindowRow>> = None;
        for source in &sources {
            let schema_err = |problem| StoreError::Schema {
                path: path.to_path_buf(),
                column: source.field.name(),
                problem,
            };
            let column = group.get_column_reader(source.index).map_err(parquet_err)?;
            let batch = source.read(column).map_err(|failure| match failure {
                ReadFailure::Parquet(source_err) => StoreError::Data {
                    path: path.to_path_buf(),
                    column: source.field.name(),
                    source: source_err,
                },
                ReadFailure::Problem(problem) => schema_err(problem),
            })?;
            let n = batch.len();
            let group_rows =
                group_rows.get_or_insert_with(|| (0..n).map(|_| blank_row()).collect());
            if n != group_rows.len() {
                return Err(schema_err(format!(
                    "has {n} values in row group {g}, where column `{}` has {}",
                    Field::Episode.name(),
                    group_rows.len()
                )));
            }
            source
                .field
                .scatter(batch, group_rows)
                .map_err(schema_err)?;
        }
        rows.extend(group_rows.into_iter().flatten());
    }
    Ok((meta, rows))
}

/// The `*.parquet` files of a dataset, sorted by name: those directly in `dir/dataset/` when that
/// directory exists, else those directly in `dir`. An error names the directory when there is
/// none.
pub fn dataset_files(dir: &Path) -> Result<Vec<PathBuf>, StoreError> {
    let nested = dir.join("dataset");
    let dir = if nested.is_dir() {
        nested
    } else {
        dir.to_path_buf()
    };
    let io_err = |source| StoreError::Io {
        path: dir.clone(),
        source,
    };
    let mut files = Vec::new();
    for entry in fs::read_dir(&dir).map_err(io_err)? {
        let path = entry.map_err(io_err)?.path();
        if path.extension().is_some_and(|e| e == "parquet") && path.is_file() {
            files.push(path);
        }
    }
    if files.is_empty() {
        return Err(StoreError::NoFiles { dir });
    }
    files.sort();
    Ok(files)
}

/// The Parquet bytes of a file of `rows` (whose feature counts are checked).
fn encode(meta: &BTreeMap<String, String>, rows: &[WindowRow]) -> Result<Vec<u8>, ParquetError> {
    let fields = Field::all()
        .map(|f| f.parquet_type().map(Arc::new))
        .collect::<Result<Vec<_>, _>>()?;
    let schema = Type::group_type_builder("window")
        .with_fields(fields)
        .build()?;
    let mut props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        // Feature values are nearly all distinct: a dictionary would only add a page.
        .set_dictionary_enabled(false)
        .set_statistics_enabled(EnabledStatistics::Chunk)
        .set_max_row_group_row_count(Some(ROW_GROUP_ROWS));
    for field in Field::all().filter(|f| f.kind() == Kind::Text) {
        // The text columns repeat a few values: a dictionary stores each once.
        props = props.set_column_dictionary_enabled(ColumnPath::new(vec![field.name()]), true);
    }

    let mut out = Vec::new();
    let mut writer =
        SerializedFileWriter::new(&mut out, Arc::new(schema), Arc::new(props.build()))?;
    for chunk in rows.chunks(ROW_GROUP_ROWS) {
        let mut group = writer.next_row_group()?;
        for field in Field::all() {
            let mut column = group
                .next_column()?
                .ok_or_else(|| ParquetError::General(format!("no column for {}", field.name())))?;
            write_batch(column.untyped(), &field.gather(chunk))?;
            column.close()?;
        }
        group.close()?;
    }
    for (key, value) in meta {
        writer.append_key_value_metadata(KeyValue::new(key.clone(), value.clone()));
    }
    writer.close()?;
    Ok(out)
}

/// Writes `bytes` to a new file `path` and waits for them to reach the disk.
fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut file = File::create(path)?;
    file.write_all(bytes)?;
    file.sync_all()
}

/// A row whose every field [`Field::scatter`] overwrites.
fn blank_row() -> WindowRow {
    WindowRow {
        episode: String::new(),
        protocol: String::new(),
        food: String::new(),
        seed: 0,
        index: 0,
        t_start: 0.0,
        t_end: 0.0,
        skill: String::new(),
        skill_t: 0.0,
        truth: String::new(),
        truth_fraction: 0.0,
        label: String::new(),
        phi_x_cm: 0.0,
        phi_z_cm: 0.0,
        force_z: 0.0,
        force_norm: 0.0,
        audio_rms: [0.0; MICS],
        features: vec![0.0; WindowRow::FEATURES],
    }
}

/// What a column holds, as Rust sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Text,
    U64,
    U32,
    F64,
    F32,
}

impl Kind {
    fn physical(self) -> PhysicalType {
        match self {
            Kind::Text => PhysicalType::BYTE_ARRAY,
            Kind::U64 => PhysicalType::INT64,
            Kind::U32 => PhysicalType::INT32,
            Kind::F64 => PhysicalType::DOUBLE,
            Kind::F32 => PhysicalType::FLOAT,
        }
    }

    fn logical(self) -> Option<LogicalType> {
        match self {
            Kind::Text => Some(LogicalType::String),
            Kind::U64 => Some(LogicalType::Integer(IntType {
                bit_width: 64,
                is_signed: false,
            })),
            Kind::U32 => Some(LogicalType::Integer(IntType {
                bit_width: 32,
                is_signed: false,
            })),
            Kind::F64 | Kind::F32 => None,
        }
    }
}

/// One column's values.
#[derive(Debug)]
enum Batch {
    Text(Vec<ByteArray>),
    U64(Vec<u64>),
    U32(Vec<u32>),
    F64(Vec<f64>),
    F32(Vec<f32>),
}

impl Batch {
    fn len(&self) -> usize {
        match self {
            Batch::Text(v) => v.len(),
            Batch::U64(v) => v.len(),
            Batch::U32(v) => v.len(),
            Batch::F64(v) => v.len(),
            Batch::F32(v) => v.len(),
        }
    }
}

/// Writes a column's values with the column's writer.
fn write_batch(writer: &mut ColumnWriter<'_>, batch: &Batch) -> Result<(), ParquetError> {
    // UINT_64 and UINT_32 columns store the unsigned value's bits in INT64 and INT32.
    match (writer, batch) {
        (ColumnWriter::ByteArrayColumnWriter(w), Batch::Text(v)) => w.write_batch(v, None, None),
        (ColumnWriter::Int64ColumnWriter(w), Batch::U64(v)) => {
            let bits: Vec<i64> = v.iter().map(|&x| x as i64).collect();
            w.write_batch(&bits, None, None)
        }
        (ColumnWriter::Int32ColumnWriter(w), Batch::U32(v)) => {
            let bits: Vec<i32> = v.iter().map(|&x| x as i32).collect();
            w.write_batch(&bits, None, None)
        }
        (ColumnWriter::DoubleColumnWriter(w), Batch::F64(v)) => w.write_batch(v, None, None),
        (ColumnWriter::FloatColumnWriter(w), Batch::F32(v)) => w.write_batch(v, None, None),
        _ => Err(ParquetError::General(
            "a column writer of another type than its values".into(),
        )),
    }
    .map(|_| ())
}

/// Why a column could not be read.
enum ReadFailure {
    /// The library could not decode it.
    Parquet(ParquetError),
    /// It decoded but does not hold what the schema says.
    Problem(String),
}

impl From<ParquetError> for ReadFailure {
    fn from(e: ParquetError) -> Self {
        ReadFailure::Parquet(e)
    }
}

/// Where a field is in a file being read.
#[derive(Debug)]
struct Source {
    field: Field,
    /// Its position among the file's leaf columns.
    index: usize,
    /// Whether its integers are unsigned (UINT_64 / UINT_32) rather than signed.
    unsigned: bool,
}

impl Source {
    /// Finds `field` among the top-level columns of `schema` and checks its type.
    fn locate(path: &Path, schema: &SchemaDescriptor, field: Field) -> Result<Source, StoreError> {
        let name = field.name();
        let problem = |problem: String| StoreError::Schema {
            path: path.to_path_buf(),
            column: name.clone(),
            problem,
        };
        let found = schema
            .columns()
            .iter()
            .position(|c| c.path().parts() == std::slice::from_ref(&name));
        let Some(index) = found else {
            return Err(problem("is missing".into()));
        };
        let column: &ColumnDescriptor = &schema.columns()[index];
        let expected = field.kind().physical();
        if column.physical_type() != expected {
            return Err(problem(format!(
                "is {}, not {expected}",
                column.physical_type()
            )));
        }
        if column.max_rep_level() > 0 {
            return Err(problem("is a list, not one value per row".into()));
        }
        let unsigned = matches!(
            column.logical_type_ref(),
            Some(LogicalType::Integer(IntType {
                is_signed: false,
                ..
            }))
        ) || matches!(
            column.converted_type(),
            ConvertedType::UINT_32 | ConvertedType::UINT_64
        );
        Ok(Source {
            field,
            index,
            unsigned,
        })
    }

    /// Reads the field's values in one row group.
    fn read(&self, column: ColumnReader) -> Result<Batch, ReadFailure> {
        let negative = |x: i64| ReadFailure::Problem(format!("holds the negative value {x}"));
        Ok(match (self.field.kind(), column) {
            (Kind::Text, ColumnReader::ByteArrayColumnReader(mut r)) => Batch::Text(drain(&mut r)?),
            (Kind::U64, ColumnReader::Int64ColumnReader(mut r)) => {
                let v = drain(&mut r)?;
                Batch::U64(if self.unsigned {
                    v.into_iter().map(|x| x as u64).collect()
                } else {
                    v.into_iter()
                        .map(|x| u64::try_from(x).map_err(|_| negative(x)))
                        .collect::<Result<_, _>>()?
                })
            }
            (Kind::U32, ColumnReader::Int32ColumnReader(mut r)) => {
                let v = drain(&mut r)?;
                Batch::U32(if self.unsigned {
                    v.into_iter().map(|x| x as u32).collect()
                } else {
                    v.into_iter()
                        .map(|x| u32::try_from(x).map_err(|_| negative(x.into())))
                        .collect::<Result<_, _>>()?
                })
            }
            (Kind::F64, ColumnReader::DoubleColumnReader(mut r)) => Batch::F64(drain(&mut r)?),
            (Kind::F32, ColumnReader::FloatColumnReader(mut r)) => Batch::F32(drain(&mut r)?),
            _ => {
                return Err(ReadFailure::Problem(format!(
                    "is not {}",
                    self.field.kind().physical()
                )));
            }
        })
    }
}

/// Every value of a column chunk; a null is an error.
fn drain<T: DataType>(reader: &mut ColumnReaderImpl<T>) -> Result<Vec<T::T>, ReadFailure> {
    let mut values = Vec::new();
    let mut levels = Vec::new();
    loop {
        levels.clear();
        let (records, read, decoded) =
            reader.read_records(READ_BATCH, Some(&mut levels), None, &mut values)?;
        if read != decoded {
            return Err(ReadFailure::Problem("holds a null".into()));
        }
        if records == 0 {
            return Ok(values);
        }
    }
}

/// The text of a column's values; an error when one is not UTF-8.
fn texts(values: Vec<ByteArray>) -> Result<Vec<String>, String> {
    values
        .iter()
        .map(|b| b.as_utf8().map(str::to_owned))
        .collect::<Result<_, _>>()
        .map_err(|e| format!("holds text that is not UTF-8 ({e})"))
}

/// A column of the file: a field of [`WindowRow`], or one element of its arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Field {
    Episode,
    Protocol,
    Food,
    Seed,
    Index,
    TStart,
    TEnd,
    Skill,
    SkillT,
    Truth,
    TruthFraction,
    Label,
    PhiXCm,
    PhiZCm,
    ForceZ,
    ForceNorm,
    AudioRms(usize),
    Feature(usize),
}

impl Field {
    /// The fields of one value, in file order.
    const SCALARS: [Field; 16] = [
        Field::Episode,
        Field::Protocol,
        Field::Food,
        Field::Seed,
        Field::Index,
        Field::TStart,
        Field::TEnd,
        Field::Skill,
        Field::SkillT,
        Field::Truth,
        Field::TruthFraction,
        Field::Label,
        Field::PhiXCm,
        Field::PhiZCm,
        Field::ForceZ,
        Field::ForceNorm,
    ];

    /// Every column, in file order.
    fn all() -> impl Iterator<Item = Field> {
        Field::SCALARS
            .into_iter()
            .chain((0..MICS).map(Field::AudioRms))
            .chain((0..WindowRow::FEATURES).map(Field::Feature))
    }

    fn name(self) -> String {
        match self {
            Field::Episode => "episode".into(),
            Field::Protocol => "protocol".into(),
            Field::Food => "food".into(),
            Field::Seed => "seed".into(),
            Field::Index => "index".into(),
            Field::TStart => "t_start".into(),
            Field::TEnd => "t_end".into(),
            Field::Skill => "skill".into(),
            Field::SkillT => "skill_t".into(),
            Field::Truth => "truth".into(),
            Field::TruthFraction => "truth_fraction".into(),
            Field::Label => "label".into(),
            Field::PhiXCm => "phi_x_cm".into(),
            Field::PhiZCm => "phi_z_cm".into(),
            Field::ForceZ => "force_z".into(),
            Field::ForceNorm => "force_norm".into(),
            Field::AudioRms(m) => format!("audio_rms_{m}"),
            Field::Feature(i) => feature_name(i).expect("every feature index has a name"),
        }
    }

    fn kind(self) -> Kind {
        match self {
            Field::Episode
            | Field::Protocol
            | Field::Food
            | Field::Skill
            | Field::Truth
            | Field::Label => Kind::Text,
            Field::Seed => Kind::U64,
            Field::Index => Kind::U32,
            Field::TStart | Field::TEnd | Field::SkillT => Kind::F64,
            Field::TruthFraction
            | Field::PhiXCm
            | Field::PhiZCm
            | Field::ForceZ
            | Field::ForceNorm
            | Field::AudioRms(_)
            | Field::Feature(_) => Kind::F32,
        }
    }

    fn parquet_type(self) -> Result<Type, ParquetError> {
        let kind = self.kind();
        Type::primitive_type_builder(&self.name(), kind.physical())
            .with_repetition(Repetition::REQUIRED)
            .with_logical_type(kind.logical())
            .build()
    }

    /// The field's values in `rows` (whose feature counts are checked).
    fn gather(self, rows: &[WindowRow]) -> Batch {
        let text = |get: fn(&WindowRow) -> &str| {
            Batch::Text(rows.iter().map(|r| ByteArray::from(get(r))).collect())
        };
        let f64s = |get: fn(&WindowRow) -> f64| Batch::F64(rows.iter().map(get).collect());
        let f32s = |get: fn(&WindowRow) -> f32| Batch::F32(rows.iter().map(get).collect());
        match self {
            Field::Episode => text(|r| &r.episode),
            Field::Protocol => text(|r| &r.protocol),
            Field::Food => text(|r| &r.food),
            Field::Seed => Batch::U64(rows.iter().map(|r| r.seed).collect()),
            Field::Index => Batch::U32(rows.iter().map(|r| r.index).collect()),
            Field::TStart => f64s(|r| r.t_start),
            Field::TEnd => f64s(|r| r.t_end),
            Field::Skill => text(|r| &r.skill),
            Field::SkillT => f64s(|r| r.skill_t),
            Field::Truth => text(|r| &r.truth),
            Field::TruthFraction => f32s(|r| r.truth_fraction),
            Field::Label => text(|r| &r.label),
            Field::PhiXCm => f32s(|r| r.phi_x_cm),
            Field::PhiZCm => f32s(|r| r.phi_z_cm),
            Field::ForceZ => f32s(|r| r.force_z),
            Field::ForceNorm => f32s(|r| r.force_norm),
            Field::AudioRms(m) => Batch::F32(rows.iter().map(|r| r.audio_rms[m]).collect()),
            Field::Feature(i) => Batch::F32(rows.iter().map(|r| r.features[i]).collect()),
        }
    }

    /// Sets the field of each of `rows` from `batch` (as long as `rows`); the error is the problem
    /// with the column.
    fn scatter(self, batch: Batch, rows: &mut [WindowRow]) -> Result<(), String> {
        fn set<T>(rows: &mut [WindowRow], values: Vec<T>, mut put: impl FnMut(&mut WindowRow, T)) {
            for (row, value) in rows.iter_mut().zip(values) {
                put(row, value);
            }
        }
        match (self, batch) {
            (Field::Episode, Batch::Text(v)) => set(rows, texts(v)?, |r, x| r.episode = x),
            (Field::Protocol, Batch::Text(v)) => set(rows, texts(v)?, |r, x| r.protocol = x),
            (Field::Food, Batch::Text(v)) => set(rows, texts(v)?, |r, x| r.food = x),
            (Field::Seed, Batch::U64(v)) => set(rows, v, |r, x| r.seed = x),
            (Field::Index, Batch::U32(v)) => set(rows, v, |r, x| r.index = x),
            (Field::TStart, Batch::F64(v)) => set(rows, v, |r, x| r.t_start = x),
            (Field::TEnd, Batch::F64(v)) => set(rows, v, |r, x| r.t_end = x),
            (Field::Skill, Batch::Text(v)) => set(rows, texts(v)?, |r, x| r.skill = x),
            (Field::SkillT, Batch::F64(v)) => set(rows, v, |r, x| r.skill_t = x),
            (Field::Truth, Batch::Text(v)) => set(rows, texts(v)?, |r, x| r.truth = x),
            (Field::TruthFraction, Batch::F32(v)) => set(rows, v, |r, x| r.truth_fraction = x),
            (Field::Label, Batch::Text(v)) => set(rows, texts(v)?, |r, x| r.label = x),
            (Field::PhiXCm, Batch::F32(v)) => set(rows, v, |r, x| r.phi_x_cm = x),
            (Field::PhiZCm, Batch::F32(v)) => set(rows, v, |r, x| r.phi_z_cm = x),
            (Field::ForceZ, Batch::F32(v)) => set(rows, v, |r, x| r.force_z = x),
            (Field::ForceNorm, Batch::F32(v)) => set(rows, v, |r, x| r.force_norm = x),
            (Field::AudioRms(m), Batch::F32(v)) => set(rows, v, |r, x| r.audio_rms[m] = x),
            (Field::Feature(i), Batch::F32(v)) => set(rows, v, |r, x| r.features[i] = x),
            (field, _) => return Err(format!("is not {}", field.kind().physical())),
        }
        Ok(())
    }
}
