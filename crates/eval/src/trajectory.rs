//! Logged trajectories of one env (`pbrsc eval --trajectory`, `play`'s
//! `trajectory.csv`): the CSV format, written and read here only, and the
//! rewards along one.
//!
//! CSV, one row per control step, one column per signal component. Headers
//! name scalars by their signal name (`z`, `dt`, `done`) and vector
//! components as `name[i]`, 0-based (`v[0]`, `q[9]`, `tau[3]`); ASCII and
//! Greek spellings (`omega[2]`, `ω[2]`) are both read. Columns for the
//! signals the program reads (and `done`) are required; others may be left
//! out and read as 0. Values are written in their shortest round-trip form,
//! so reading a written file back is exact.

use super::Evaluator;
use pbrsc_lang::check::canonical;
use pbrsc_schema::{Schema, SignalBatch, SignalId};
use std::collections::HashMap;

/// A trajectory as one-env signal batches, one per row.
#[derive(Debug)]
pub struct Trajectory {
    pub rows: Vec<SignalBatch>,
}

/// Why a trajectory could not be read: a message naming the column or line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct TrajectoryError(pub String);

fn error<T>(message: String) -> Result<T, TrajectoryError> {
    Err(TrajectoryError(message))
}

/// The signal component a header names.
fn parse_header(header: &str, schema: &Schema) -> Result<(SignalId, usize), TrajectoryError> {
    let (name, index) = match header.find('[') {
        Some(open) if header.ends_with(']') => {
            let index = &header[open + 1..header.len() - 1];
            match index.trim().parse::<usize>() {
                Ok(i) => (&header[..open], Some(i)),
                Err(_) => {
                    return error(format!(
                        "column `{header}`: `{index}` is not a component index"
                    ));
                }
            }
        }
        _ => (header, None),
    };
    let name = name.trim();
    let Some(signal) = schema
        .lookup(name)
        .or_else(|| schema.lookup(&canonical(name)))
    else {
        return error(format!(
            "column `{header}`: `{name}` is not a signal of `{}`",
            schema.env
        ));
    };
    let width = schema.width(signal);
    let canonical_name = schema.signal(signal).name;
    match (index, width) {
        (None, 1) | (Some(0), 1) => Ok((signal, 0)),
        (None, _) => error(format!(
            "column `{header}`: `{canonical_name}` has {width} components; name one as `{canonical_name}[0]` to `{canonical_name}[{}]`",
            width - 1
        )),
        (Some(i), _) if i < width => Ok((signal, i)),
        (Some(i), _) => error(format!(
            "column `{header}`: `{canonical_name}` has {width} components, so index {i} is out of range"
        )),
    }
}

/// `name[i]` (or `name` for a scalar), as headers and messages write a component.
fn component_name(schema: &Schema, signal: SignalId, component: usize) -> String {
    let name = schema.signal(signal).name;
    if schema.width(signal) == 1 {
        name.to_string()
    } else {
        format!("{name}[{component}]")
    }
}

/// One-env signal batches as trajectory CSV, every component of `schema` a
/// column, in the schema's order.
pub fn write_trajectory<'a>(
    schema: &Schema,
    rows: impl IntoIterator<Item = &'a SignalBatch>,
) -> Vec<u8> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    let header = (0..schema.signals.len()).flat_map(|s| {
        let signal = SignalId(s as u32);
        (0..schema.width(signal)).map(move |c| component_name(schema, signal, c))
    });
    // Writing into memory cannot fail: the writer only reports io errors.
    let _ = writer.write_record(header);
    for row in rows {
        let _ = writer.write_record(row.as_slice().iter().map(|v| v.to_string()));
    }
    writer.into_inner().unwrap_or_default()
}

/// Reads a trajectory from CSV text; every component of `required` signals
/// must have a column.
pub fn read_trajectory(
    text: &str,
    schema: &Schema,
    required: &[SignalId],
) -> Result<Trajectory, TrajectoryError> {
    let mut rows = Vec::new();
    for_each_row(text.as_bytes(), schema, required, |row| {
        rows.push(row.clone())
    })?;
    Ok(Trajectory { rows })
}

/// Calls `each` with every row of the CSV `input` in turn, read one at a
/// time into one batch (so a trajectory of any length takes the memory of
/// one row); every component of `required` signals must have a column.
pub fn for_each_row(
    input: impl std::io::Read,
    schema: &Schema,
    required: &[SignalId],
    mut each: impl FnMut(&SignalBatch),
) -> Result<(), TrajectoryError> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(input);
    let headers = match reader.headers() {
        Ok(h) => h.clone(),
        Err(e) => return error(format!("cannot read the header row: {e}")),
    };
    let columns = read_columns(&headers, schema, required)?;
    // `done` marks the end of an episode: 0 or 1, nothing else.
    let done = schema.lookup("done");
    let mut row = SignalBatch::new(schema, 1);
    let mut record = csv::StringRecord::new();
    let mut n_rows = 0usize;
    loop {
        match reader.read_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return error(format!("malformed CSV: {e}")),
        }
        let line = record.position().map_or(0, |p| p.line());
        for (cell, &(signal, component)) in record.iter().zip(&columns) {
            let is_done = Some(signal) == done;
            let value = read_cell(cell, is_done).map_err(|why| {
                TrajectoryError(format!(
                    "line {line}, column `{}`: `{cell}` {why}",
                    component_name(schema, signal, component)
                ))
            })?;
            row.set(signal, component, 0, value);
        }
        each(&row);
        n_rows += 1;
    }
    if n_rows == 0 {
        return error("the file has a header but no rows: there is no step to evaluate".into());
    }
    Ok(())
}

/// `[total, term...]` for each row of the CSV `input`, streamed: what
/// [`rewards_along`] gives for the trajectory, without holding it.
pub fn rewards_of_csv(
    input: impl std::io::Read,
    evaluator: &mut Evaluator,
    schema: &Schema,
    required: &[SignalId],
) -> Result<Vec<Vec<f32>>, TrajectoryError> {
    let done = schema.lookup("done");
    let mut out = Vec::new();
    let mut starts_episode = true;
    for_each_row(input, schema, required, |row| {
        out.push(reward_row(evaluator, row, starts_episode));
        starts_episode = done.is_some_and(|d| row.get(d, 0, 0) != 0.0);
    })?;
    Ok(out)
}

/// The rewards of one row, the evaluator reset with it first when it starts an episode.
fn reward_row(evaluator: &mut Evaluator, row: &SignalBatch, starts_episode: bool) -> Vec<f32> {
    if starts_episode {
        evaluator.reset(&[0], row);
    }
    let rewards = evaluator.eval(row);
    let mut values = vec![rewards.total[0]];
    values.extend_from_slice(rewards.terms);
    values
}

/// The column of each header, every `required` component among them, none twice.
fn read_columns(
    headers: &csv::StringRecord,
    schema: &Schema,
    required: &[SignalId],
) -> Result<Vec<(SignalId, usize)>, TrajectoryError> {
    let mut columns = Vec::with_capacity(headers.len());
    let mut seen: HashMap<(SignalId, usize), String> = HashMap::new();
    for header in headers.iter() {
        let column = parse_header(header, schema)?;
        if let Some(first) = seen.insert(column, header.to_string()) {
            return error(format!(
                "columns `{first}` and `{header}` name the same signal component"
            ));
        }
        columns.push(column);
    }
    for &signal in required {
        for c in 0..schema.width(signal) {
            if !seen.contains_key(&(signal, c)) {
                return error(format!(
                    "column `{}` is missing: the spec reads it",
                    component_name(schema, signal, c)
                ));
            }
        }
    }
    Ok(columns)
}

/// A cell's value, or why it is not one: a finite number, and for `done`
/// (the end of an episode) 0 or 1, nothing else.
fn read_cell(cell: &str, is_done: bool) -> Result<f32, &'static str> {
    match cell.parse::<f32>() {
        Ok(v) if !v.is_finite() => Err("is not a finite number (a logged signal is always finite)"),
        Ok(v) if is_done && v != 0.0 && v != 1.0 => Err("is neither 0 nor 1 (1 ends an episode)"),
        Ok(v) => Ok(v),
        Err(_) => Err("is not a number"),
    }
}

/// `[total, term...]` for each row, with episodes starting at the first row
/// and after every row whose `done` is set: the evaluator is reset with a
/// row that starts an episode and then evaluates it, so no potential
/// difference crosses an episode boundary and history starts at zero.
pub fn rewards_along(
    evaluator: &mut Evaluator,
    rows: &[SignalBatch],
    done: Option<SignalId>,
) -> Vec<Vec<f32>> {
    let mut out = Vec::with_capacity(rows.len());
    let mut starts_episode = true;
    for row in rows {
        out.push(reward_row(evaluator, row, starts_episode));
        starts_episode = done.is_some_and(|d| row.get(d, 0, 0) != 0.0);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use pbrsc_schema::humanoid;

    #[test]
    fn headers_accept_ascii_greek_and_components() {
        let schema = humanoid();
        let omega = schema.lookup("omega").unwrap();
        assert_eq!(parse_header("ω[2]", &schema).unwrap(), (omega, 2));
        assert_eq!(parse_header("omega[2]", &schema).unwrap(), (omega, 2));
        assert_eq!(
            parse_header("z", &schema).unwrap(),
            (schema.lookup("z").unwrap(), 0)
        );
        assert!(parse_header("q", &schema).unwrap_err().0.contains("q[0]"));
        assert!(
            parse_header("q[10]", &schema)
                .unwrap_err()
                .0
                .contains("out of range")
        );
        assert!(
            parse_header("hieght", &schema)
                .unwrap_err()
                .0
                .contains("not a signal")
        );
        assert!(
            parse_header("q[x]", &schema)
                .unwrap_err()
                .0
                .contains("not a component index")
        );
    }

    #[test]
    fn missing_and_malformed_cells_name_their_column() {
        let schema = humanoid();
        let z = schema.lookup("z").unwrap();
        let dt = schema.lookup("dt").unwrap();
        let err = read_trajectory("z\n1\n", &schema, &[z, dt]).unwrap_err();
        assert_eq!(err.0, "column `dt` is missing: the spec reads it");
        let err = read_trajectory("z,dt\n1,0.01\n2,oops\n", &schema, &[z, dt]).unwrap_err();
        assert_eq!(err.0, "line 3, column `dt`: `oops` is not a number");
        let err = read_trajectory("z,dt\n1,0.01,5\n", &schema, &[z]).unwrap_err();
        assert!(err.0.starts_with("malformed CSV"), "{}", err.0);
        for (cell, why) in [
            ("NaN", "`NaN` is not a finite number"),
            ("inf", "`inf` is not a finite number"),
            ("-inf", "`-inf` is not a finite number"),
        ] {
            let text = format!("z,dt\n1,0.01\n{cell},0.01\n");
            let err = read_trajectory(&text, &schema, &[z, dt]).unwrap_err();
            assert!(
                err.0.starts_with(&format!("line 3, column `z`: {why}")),
                "{}",
                err.0
            );
        }
        let err = read_trajectory("z,dt,done\n1,0.01,0\n1,0.01,0.5\n", &schema, &[z]).unwrap_err();
        assert!(
            err.0
                .starts_with("line 3, column `done`: `0.5` is neither 0 nor 1"),
            "{}",
            err.0
        );
        assert!(read_trajectory("z,dt,done\n1,0.01,1\n", &schema, &[z]).is_ok());
        let err = read_trajectory("z,dt\n", &schema, &[z, dt]).unwrap_err();
        assert!(err.0.contains("header but no rows"), "{}", err.0);
        let ok = read_trajectory("z , dt\n 1.5 , 0.01\n", &schema, &[z, dt]).unwrap();
        assert_eq!(ok.rows[0].get(z, 0, 0), 1.5);
    }
}
