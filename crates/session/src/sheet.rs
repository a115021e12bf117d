//! Spreadsheets (`.xlsx`, `.xlsm`, `.xlsb`, `.xls`, `.ods`) read as text
//! cells through calamine, so that choosing columns and reading numbers
//! work, and fail, exactly as for a text file.

use std::io::Cursor;
use std::path::Path;

use calamine::{Data, Ods, Reader, Sheets, Xls, Xlsb, Xlsx};

use crate::error::{Error, Result};
use crate::import::{Place, RawTable};

/// Compound-document signature of Excel 97-2003 files.
const OLE_MAGIC: [u8; 8] = [0xD0, 0xCF, 0x11, 0xE0, 0xA1, 0xB1, 0x1A, 0xE1];

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Whether the file's name says it is a spreadsheet.
pub(crate) fn has_sheet_extension(path: &Path) -> bool {
    matches!(
        extension(path).as_str(),
        "xlsx" | "xlsm" | "xlsb" | "xls" | "ods"
    )
}

/// Whether the file is a spreadsheet, by name or (for `.xls` saved under
/// another name) by signature.
pub(crate) fn is_sheet(path: &Path, bytes: &[u8]) -> bool {
    has_sheet_extension(path) || bytes.starts_with(&OLE_MAGIC)
}

/// Reads one sheet of a workbook: `sheet` is a sheet's name or else a
/// 0-based index; `None` is the first sheet. Rows are numbered as the
/// spreadsheet program shows them (1 is the top row) and column indices
/// count from column A, whatever range the sheet actually uses.
pub(crate) fn sheet_table(path: &Path, bytes: Vec<u8>, sheet: Option<&str>) -> Result<RawTable> {
    // The reader parses untrusted zip and XML; a bug in it must end as an
    // error naming the file, not as a crash of the import.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        read_sheet(path, bytes, sheet)
    }))
    .unwrap_or_else(|_| {
        Err(Error::invalid(
            path,
            "the spreadsheet reader failed on this file (is it damaged?)",
        ))
    })
}

fn open(path: &Path, bytes: Vec<u8>) -> Result<Sheets<Cursor<Vec<u8>>>> {
    let ole = bytes.starts_with(&OLE_MAGIC);
    let cursor = Cursor::new(bytes);
    let fail = |kind: &str, e: &dyn std::fmt::Display| {
        Error::invalid(path, format!("cannot be read as {kind}: {e}"))
    };
    Ok(match extension(path).as_str() {
        _ if ole => {
            Sheets::Xls(Xls::new(cursor).map_err(|e| fail("an Excel 97-2003 (.xls) workbook", &e))?)
        }
        "xlsb" => Sheets::Xlsb(
            Xlsb::new(cursor).map_err(|e| fail("an Excel binary (.xlsb) workbook", &e))?,
        ),
        "ods" => Sheets::Ods(
            Ods::new(cursor).map_err(|e| fail("an OpenDocument (.ods) spreadsheet", &e))?,
        ),
        "xls" => {
            Sheets::Xls(Xls::new(cursor).map_err(|e| fail("an Excel 97-2003 (.xls) workbook", &e))?)
        }
        _ => Sheets::Xlsx(Xlsx::new(cursor).map_err(|e| fail("an Excel (.xlsx) workbook", &e))?),
    })
}

fn read_sheet(path: &Path, bytes: Vec<u8>, sheet: Option<&str>) -> Result<RawTable> {
    let mut book = open(path, bytes)?;
    let names = book.sheet_names();
    let listed = || {
        names
            .iter()
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let name = match sheet {
        None => names
            .first()
            .cloned()
            .ok_or_else(|| Error::invalid(path, "holds no sheets"))?,
        // A sheet called "2019" is meant by --sheet 2019 before the
        // 2020th sheet is.
        Some(wanted) => match names.iter().find(|n| n.as_str() == wanted) {
            Some(n) => n.clone(),
            None => match wanted.trim().parse::<usize>() {
                Ok(i) if i < names.len() => names[i].clone(),
                Ok(i) => {
                    return Err(Error::invalid(
                        path,
                        format!(
                            "--sheet {i}: the file has {} sheets (indices 0 to {}: {})",
                            names.len(),
                            names.len().saturating_sub(1),
                            listed()
                        ),
                    ));
                }
                Err(_) => {
                    return Err(Error::invalid(
                        path,
                        format!(
                            "has no sheet `{wanted}` (its sheets: {}); choose one with --sheet NAME or 0-based index",
                            listed()
                        ),
                    ));
                }
            },
        },
    };
    let range = book
        .worksheet_range(&name)
        .map_err(|e| Error::invalid(path, format!("sheet `{name}` cannot be read: {e}")))?;
    let Some((row0, col0)) = range.start() else {
        return Err(Error::invalid(
            path,
            format!("sheet `{name}` is empty (no header and no data rows)"),
        ));
    };
    let pad = col0 as usize;
    let mut rows = range
        .rows()
        .enumerate()
        .filter(|(_, cells)| cells.iter().any(|c| !matches!(c, Data::Empty)))
        .map(|(i, cells)| {
            let mut text = vec![String::new(); pad];
            text.extend(cells.iter().map(ToString::to_string));
            (row0 as usize + i + 1, text)
        });
    let Some((first_row, first)) = rows.next() else {
        return Err(Error::invalid(
            path,
            format!("sheet `{name}` is empty (no header and no data rows)"),
        ));
    };
    // The padding in front of the used range is empty, not a header.
    let is_header = first
        .iter()
        .any(|c| !c.trim().is_empty() && c.trim().parse::<f64>().is_err());
    let mut table_rows = Vec::new();
    let header = if is_header {
        Some(first.iter().map(|c| c.trim().to_string()).collect())
    } else {
        table_rows.push((first_row, first));
        None
    };
    table_rows.extend(rows);
    Ok(RawTable {
        header,
        rows: table_rows,
        place: Place::Sheet(name),
    })
}
