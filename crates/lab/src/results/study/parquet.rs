//! `runs.parquet`: the rows of `runs.csv` as a Parquet file (feature `parquet`), one column
//! per field, typed: integers for the run, seed and joint, strings for the controller and
//! label, doubles for the drawn variations and the metrics (null where the run diverged), a
//! boolean `diverged` and a nullable `diverged_time`.

use super::csv_header;
use crate::metrics::Metrics;
use crate::study::{PARAMETERS, StudyRow};
use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;
use std::path::Path;
use std::sync::Arc;

/// One column's values: `None` is null.
enum Column {
    Int(Vec<i64>),
    Text(Vec<ByteArray>),
    Double(Vec<Option<f64>>),
    Bool(Vec<bool>),
}

fn columns(rows: &[StudyRow]) -> Vec<Column> {
    let mut cols = vec![
        Column::Int(rows.iter().map(|r| r.run as i64).collect()),
        Column::Int(rows.iter().map(|r| r.seed as i64).collect()),
        Column::Int(rows.iter().map(|r| r.joint as i64).collect()),
        Column::Text(rows.iter().map(|r| r.controller.name().into()).collect()),
        Column::Text(rows.iter().map(|r| r.label.as_str().into()).collect()),
    ];
    for p in 0..PARAMETERS.len() {
        cols.push(Column::Double(
            rows.iter().map(|r| Some(r.variation[p])).collect(),
        ));
    }
    for m in 0..Metrics::KEYS.len() {
        cols.push(Column::Double(
            rows.iter()
                .map(|r| r.metrics.map(|x| x.entries()[m].1))
                .collect(),
        ));
    }
    cols.push(Column::Bool(
        rows.iter().map(|r| r.diverged_time.is_some()).collect(),
    ));
    cols.push(Column::Double(
        rows.iter().map(|r| r.diverged_time).collect(),
    ));
    cols
}

/// Writes `rows` to `path`.
pub fn write(path: &Path, rows: &[StudyRow]) -> Result<(), parquet::errors::ParquetError> {
    let cols = columns(rows);
    let fields: Vec<String> = csv_header()
        .iter()
        .zip(&cols)
        .map(|(name, col)| match col {
            Column::Int(_) => format!("required int64 {name};"),
            Column::Text(_) => format!("required binary {name} (UTF8);"),
            Column::Double(_) => format!("optional double {name};"),
            Column::Bool(_) => format!("required boolean {name};"),
        })
        .collect();
    let schema = Arc::new(parse_message_type(&format!(
        "message runs {{ {} }}",
        fields.join(" ")
    ))?);
    let file = std::fs::File::create(path)?;
    let mut writer =
        SerializedFileWriter::new(file, schema, Arc::new(WriterProperties::builder().build()))?;
    let mut group = writer.next_row_group()?;
    for col in &cols {
        let mut w = group
            .next_column()?
            .expect("one column writer per schema field");
        match col {
            Column::Int(v) => {
                w.typed::<Int64Type>().write_batch(v, None, None)?;
            }
            Column::Text(v) => {
                w.typed::<ByteArrayType>().write_batch(v, None, None)?;
            }
            Column::Bool(v) => {
                w.typed::<BoolType>().write_batch(v, None, None)?;
            }
            Column::Double(v) => {
                let present: Vec<f64> = v.iter().flatten().copied().collect();
                let levels: Vec<i16> = v.iter().map(|x| x.is_some() as i16).collect();
                w.typed::<DoubleType>()
                    .write_batch(&present, Some(&levels), None)?;
            }
        }
        w.close()?;
    }
    group.close()?;
    writer.close()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;

    #[test]
    fn rows_read_back_with_their_nulls() {
        let metrics = Metrics::from_values(core::array::from_fn(|i| i as f64 * 0.5));
        let row = |run: u64, diverged: Option<f64>| StudyRow {
            run,
            seed: 7,
            joint: 2,
            controller: crate::scenario::ControllerKind::RbfSta,
            label: "RBF-STA".into(),
            variation: [0.1, -0.2, 0.0, 0.05, 0.19],
            metrics: diverged.is_none().then_some(metrics),
            diverged_time: diverged,
        };
        let rows = vec![row(0, None), row(1, Some(3.25)), row(2, None)];
        // Removed when the test ends, also when it fails.
        let scratch = tempfile::tempdir().unwrap();
        let path = scratch.path().join("runs.parquet");
        write(&path, &rows).unwrap();
        let reader = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
        assert_eq!(reader.metadata().file_metadata().num_rows(), 3);
        let header = csv_header();
        let back: Vec<_> = reader
            .get_row_iter(None)
            .unwrap()
            .map(|r| r.unwrap())
            .collect();
        let get = |r: usize, name: &str| {
            let i = header.iter().position(|h| h == name).unwrap();
            back[r].get_column_iter().nth(i).unwrap().1.clone()
        };
        assert_eq!(get(1, "run"), Field::Long(1));
        assert_eq!(get(1, "label"), Field::Str("RBF-STA".into()));
        assert_eq!(get(0, "v_stiffness"), Field::Double(0.19));
        assert_eq!(get(2, "ise"), Field::Double(0.0));
        assert_eq!(get(2, "mse"), Field::Double(0.5));
        assert_eq!(get(1, "ise"), Field::Null);
        assert_eq!(get(1, "diverged"), Field::Bool(true));
        assert_eq!(get(1, "diverged_time"), Field::Double(3.25));
        assert_eq!(get(0, "diverged_time"), Field::Null);
    }
}
