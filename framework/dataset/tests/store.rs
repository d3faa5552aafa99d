//! The Parquet store: round trips, byte-identical files, and the errors of broken files.

use std::collections::BTreeMap;
use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use parquet::basic::{LogicalType, Repetition, Type as PhysicalType};
use parquet::column::writer::ColumnWriter;
use parquet::data_type::ByteArray;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use sous_dataset::store::{
    ROW_GROUP_ROWS, StoreError, column_names, dataset_files, read_windows, write_windows,
};
use sous_dataset::{MICS, WindowRow};
use sous_features::layout::feature_name;

/// A fresh, empty directory for one test.
fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("sous-dataset-store")
        .join(test);
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).expect("creates the scratch directory");
    dir
}

/// Row `i` of a test episode: every field differs from row to row and from the other fields.
fn row(i: u32) -> WindowRow {
    let x = i as f32;
    WindowRow {
        episode: format!("slicing/cucumber/{i}"),
        protocol: ["board_hits", "food_hits", "slicing"][i as usize % 3].into(),
        food: if i == 1 {
            "jalapeño".into()
        } else {
            "cucumber".into()
        },
        seed: u64::MAX - u64::from(i),
        index: if i == 2 { u32::MAX } else { i },
        t_start: 0.1 * f64::from(i) + 1e-12,
        t_end: 0.1 * f64::from(i) + 0.1,
        skill: if i == 0 {
            String::new()
        } else {
            "move_until_contact".into()
        },
        skill_t: 2.5 + f64::from(i),
        truth: ["free", "food", "board"][i as usize % 3].into(),
        truth_fraction: 0.5 + 0.01 * x,
        label: if i == 0 { String::new() } else { "food".into() },
        phi_x_cm: 1.25 + x,
        phi_z_cm: -0.75 - x,
        force_z: -3.5 * x,
        force_norm: 4.0 + x,
        audio_rms: std::array::from_fn(|m| 0.001 * (m as f32 + 1.0) + x),
        features: (0..WindowRow::FEATURES)
            .map(|k| k as f32 * 0.5 - x * 1000.0)
            .collect(),
    }
}

fn meta() -> BTreeMap<String, String> {
    BTreeMap::from([
        ("sous.window_s".to_string(), "0.1".to_string()),
        ("sous.episode".to_string(), "slicing/cucumber/7".to_string()),
        ("sous.empty".to_string(), String::new()),
    ])
}

/// The message of an error, which must name `path`.
fn assert_names(err: &StoreError, path: &Path) -> String {
    let message = err.to_string();
    println!("{message}");
    assert!(
        message.contains(&path.display().to_string()),
        "`{message}` does not name {}",
        path.display()
    );
    message
}

#[test]
fn rows_and_meta_come_back_equal() {
    let dir = scratch("round_trip");
    let path = dir.join("episode.parquet");
    let rows: Vec<WindowRow> = (0..4).map(row).collect();
    write_windows(&path, &meta(), &rows).expect("writes");
    let (read_meta, read_rows) = read_windows(&path).expect("reads");
    assert_eq!(read_rows, rows);
    for (key, value) in meta() {
        assert_eq!(read_meta.get(&key), Some(&value), "meta key {key}");
    }
    assert!(!path.with_extension("parquet.tmp").exists());

    // The file's columns are the documented ones, in order, and all REQUIRED.
    let reader = SerializedFileReader::new(File::open(&path).expect("opens")).expect("parses");
    let schema = reader.metadata().file_metadata().schema_descr();
    let names: Vec<String> = schema
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    assert_eq!(names, column_names());
    assert!(
        schema
            .columns()
            .iter()
            .all(|c| c.self_type().get_basic_info().repetition() == Repetition::REQUIRED)
    );
    assert_eq!(reader.metadata().file_metadata().num_rows(), 4);

    // No rows is a file too.
    let empty = dir.join("empty.parquet");
    write_windows(&empty, &BTreeMap::new(), &[]).expect("writes no rows");
    let (_, none) = read_windows(&empty).expect("reads no rows");
    assert!(none.is_empty());
}

#[test]
fn many_rows_span_row_groups() {
    let dir = scratch("row_groups");
    let path = dir.join("long.parquet");
    let n = ROW_GROUP_ROWS + 3;
    let rows: Vec<WindowRow> = (0..n as u32)
        .map(|i| WindowRow {
            index: i,
            t_start: f64::from(i) * 0.1,
            features: vec![i as f32; WindowRow::FEATURES],
            ..row(3)
        })
        .collect();
    write_windows(&path, &meta(), &rows).expect("writes");
    let reader = SerializedFileReader::new(File::open(&path).expect("opens")).expect("parses");
    assert_eq!(reader.num_row_groups(), 2);
    let (_, read_rows) = read_windows(&path).expect("reads");
    assert_eq!(read_rows, rows);
}

#[test]
fn the_same_rows_give_the_same_bytes() {
    let dir = scratch("identical");
    let rows: Vec<WindowRow> = (0..3).map(row).collect();
    let (a, b) = (dir.join("a.parquet"), dir.join("b.parquet"));
    write_windows(&a, &meta(), &rows).expect("writes a");
    write_windows(&b, &meta(), &rows).expect("writes b");
    let bytes = fs::read(&a).expect("reads a");
    assert!(bytes.starts_with(b"PAR1") && bytes.ends_with(b"PAR1"));
    assert_eq!(bytes, fs::read(&b).expect("reads b"));

    // ...and other rows other bytes.
    let mut other = rows.clone();
    other[1].features[5] += 1.0;
    write_windows(&b, &meta(), &other).expect("rewrites b");
    assert_ne!(bytes, fs::read(&b).expect("reads b again"));
}

#[test]
fn a_row_with_the_wrong_feature_count_is_refused() {
    let dir = scratch("feature_count");
    let path = dir.join("bad.parquet");
    let mut rows: Vec<WindowRow> = (0..3).map(row).collect();
    rows[1].features.pop();
    let err = write_windows(&path, &meta(), &rows).expect_err("refuses");
    assert!(
        matches!(err, StoreError::FeatureCount { row: 1, got } if got == WindowRow::FEATURES - 1),
        "{err:?}"
    );
    assert!(!path.exists());
}

#[test]
fn a_file_that_is_not_parquet_is_named() {
    let dir = scratch("not_parquet");
    let path = dir.join("notes.parquet");
    fs::write(&path, "episode,label\nslicing/cucumber/0,food\n").expect("writes csv");
    let err = read_windows(&path).expect_err("refuses");
    assert!(matches!(err, StoreError::Parquet { .. }), "{err:?}");
    assert_names(&err, &path);

    let missing = dir.join("absent.parquet");
    let err = read_windows(&missing).expect_err("refuses");
    assert!(matches!(err, StoreError::Io { .. }), "{err:?}");
    assert_names(&err, &missing);
}

#[test]
fn a_truncated_file_is_named() {
    let dir = scratch("truncated");
    let path = dir.join("cut.parquet");
    write_windows(&path, &meta(), &(0..3).map(row).collect::<Vec<_>>()).expect("writes");
    let bytes = fs::read(&path).expect("reads");
    fs::write(&path, &bytes[..bytes.len() / 2]).expect("truncates");
    let err = read_windows(&path).expect_err("refuses");
    assert!(matches!(err, StoreError::Parquet { .. }), "{err:?}");
    assert_names(&err, &path);
}

/// Writes a Parquet file of one REQUIRED column `episode` of the given type, three rows.
fn write_one_column(path: &Path, physical: PhysicalType) {
    let logical = (physical == PhysicalType::BYTE_ARRAY).then_some(LogicalType::String);
    let column = Type::primitive_type_builder("episode", physical)
        .with_repetition(Repetition::REQUIRED)
        .with_logical_type(logical)
        .build()
        .expect("column type");
    let schema = Type::group_type_builder("schema")
        .with_fields(vec![Arc::new(column)])
        .build()
        .expect("schema");
    let file = File::create(path).expect("creates");
    let props = Arc::new(WriterProperties::builder().build());
    let mut writer = SerializedFileWriter::new(file, Arc::new(schema), props).expect("writer");
    let mut group = writer.next_row_group().expect("row group");
    let mut column = group.next_column().expect("column").expect("one column");
    match column.untyped() {
        ColumnWriter::ByteArrayColumnWriter(w) => {
            let v: Vec<ByteArray> = ["a", "b", "c"].into_iter().map(ByteArray::from).collect();
            w.write_batch(&v, None, None).expect("writes text");
        }
        ColumnWriter::Int64ColumnWriter(w) => {
            w.write_batch(&[1, 2, 3], None, None)
                .expect("writes integers");
        }
        _ => panic!("the test writes text or INT64"),
    }
    column.close().expect("closes column");
    group.close().expect("closes group");
    writer.close().expect("closes file");
}

#[test]
fn a_missing_column_is_named_with_the_file() {
    let dir = scratch("missing_column");
    let path = dir.join("episode_only.parquet");
    write_one_column(&path, PhysicalType::BYTE_ARRAY);
    let err = read_windows(&path).expect_err("refuses");
    match &err {
        StoreError::Schema {
            column, problem, ..
        } => {
            assert_eq!(column, "protocol");
            assert_eq!(problem, "is missing");
        }
        other => panic!("expected a schema error, got {other:?}"),
    }
    let message = assert_names(&err, &path);
    assert!(message.contains("protocol"), "{message}");
}

#[test]
fn a_column_of_another_type_is_named_with_the_file() {
    let dir = scratch("wrong_type");
    let path = dir.join("episode_int.parquet");
    write_one_column(&path, PhysicalType::INT64);
    let err = read_windows(&path).expect_err("refuses");
    match &err {
        StoreError::Schema {
            column, problem, ..
        } => {
            assert_eq!(column, "episode");
            assert!(problem.contains("INT64"), "{problem}");
        }
        other => panic!("expected a schema error, got {other:?}"),
    }
    let message = assert_names(&err, &path);
    assert!(message.contains("episode"), "{message}");
}

#[test]
fn dataset_files_are_found_sorted_or_their_absence_named() {
    let dir = scratch("dataset_files");
    let err = dataset_files(&dir).expect_err("an empty directory has none");
    assert!(matches!(err, StoreError::NoFiles { .. }), "{err:?}");
    assert_names(&err, &dir);

    // Files directly in the directory, when it has no dataset/.
    for name in ["b.parquet", "a.parquet", "notes.txt", "c.parquet.tmp"] {
        fs::write(dir.join(name), "x").expect("writes");
    }
    assert_eq!(
        dataset_files(&dir).expect("finds"),
        vec![dir.join("a.parquet"), dir.join("b.parquet")]
    );

    // A dataset/ folder takes precedence over the directory's own files.
    let nested = dir.join("dataset");
    fs::create_dir(&nested).expect("creates dataset/");
    let err = dataset_files(&dir).expect_err("an empty dataset/ has none");
    assert_names(&err, &nested);
    for name in [
        "slicing_2.parquet",
        "board_hits_0.parquet",
        "food_hits_1.parquet",
    ] {
        fs::write(nested.join(name), "x").expect("writes");
    }
    fs::create_dir(nested.join("old.parquet")).expect("a directory is not a file");
    assert_eq!(
        dataset_files(&dir).expect("finds"),
        vec![
            nested.join("board_hits_0.parquet"),
            nested.join("food_hits_1.parquet"),
            nested.join("slicing_2.parquet"),
        ]
    );
}

#[test]
fn the_column_list_is_the_rows_fields_then_the_named_features() {
    let names = column_names();
    assert_eq!(names.len(), 16 + MICS + WindowRow::FEATURES);
    assert_eq!(names[..4], ["episode", "protocol", "food", "seed"]);
    assert_eq!(names[16], "audio_rms_0");
    assert_eq!(names[20], "mic0.mfcc.0");
    for (i, name) in names[16 + MICS..].iter().enumerate() {
        assert_eq!(Some(name), feature_name(i).as_ref());
    }
    let unique: std::collections::BTreeSet<&String> = names.iter().collect();
    assert_eq!(unique.len(), names.len());
}

/// Writes a small dataset for `check_dataset.py` into `$SOUS_STORE_EXAMPLE` (default: the
/// target's temporary directory): `cargo test -p sous-dataset --test store -- --ignored`.
#[test]
#[ignore = "writes an example dataset for check_dataset.py"]
fn write_example_dataset() {
    let dir = std::env::var_os("SOUS_STORE_EXAMPLE")
        .map(PathBuf::from)
        .unwrap_or_else(|| scratch("example"));
    let dataset = dir.join("dataset");
    fs::create_dir_all(&dataset).expect("creates dataset/");
    for episode in 0..2u32 {
        let rows: Vec<WindowRow> = (0..5)
            .map(|i| WindowRow {
                index: i,
                ..row(i + episode)
            })
            .collect();
        let path = dataset.join(format!("slicing_{episode}.parquet"));
        write_windows(&path, &meta(), &rows).expect("writes");
        println!("wrote {}", path.display());
    }
    // A file another tool rewrote, when one is given, must read back too.
    if let Some(rewritten) = std::env::var_os("SOUS_STORE_REWRITTEN") {
        let (meta, rows) = read_windows(Path::new(&rewritten)).expect("reads the rewritten file");
        println!(
            "read {} rows and {} meta keys from {}",
            rows.len(),
            meta.len(),
            Path::new(&rewritten).display()
        );
        let (_, original) = read_windows(&dataset.join("slicing_0.parquet")).expect("reads");
        assert_eq!(rows, original);
    }
}
