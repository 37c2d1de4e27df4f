//! VTK XML documents (`.vtp` PolyData, `.vti` ImageData) in either of two encodings.
//!
//! - **binary** (the default): every `DataArray` is `format="appended"` and points by `offset`
//!   into one `<AppendedData encoding="raw">` section at the end of the file. Each array there
//!   is zlib-compressed the way `vtkZLibDataCompressor` reads it: the array's little-endian
//!   bytes cut into blocks of [`BLOCK`] bytes, each block compressed on its own, preceded by a
//!   header of UInt64 words (`header_type="UInt64"`): the number of blocks, the block size, the
//!   size of the last block if it is partial (else 0), then the compressed size of every block.
//!   The blocks are compressed in parallel; a block's bytes depend only on its input, so the
//!   file is the same for any thread count.
//! - **ascii**: the numbers as text inside each `DataArray` (`{:e}`, Rust's shortest form that
//!   reads back to the same `f64`).
//!
//! String arrays (the `units` of the field data) are always written as ASCII codes (VTK's
//! form: each string's bytes as signed integers, each string ended by 0), which VTK reads in a
//! file of either encoding.
//!
//! NOTE: we write our own instead of using the `vtkio` crate: its writer (0.7.0-rc2, a release
//! candidate; the last release is 0.6) puts binary data inline as base64, not as appended raw
//! data, so files are a third larger and every array is encoded twice; the format needs only
//! the few lines here and `flate2`, and the Python test reads every file with the VTK library.

use crate::spec::VtkFormat;
use flate2::Compression;
use flate2::write::ZlibEncoder;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::io::Write as _;

/// Uncompressed bytes per compressed block (VTK's own default).
pub const BLOCK: usize = 32 * 1024;

/// Arrays longer than this many bytes are compressed on the thread pool.
const PARALLEL_FROM: usize = 16 * BLOCK;

/// The values of one array.
#[derive(Debug, Clone, Copy)]
pub enum Values<'a> {
    /// `Float64`.
    F64(&'a [f64]),
    /// `Int64`.
    I64(&'a [i64]),
    /// `UInt8`.
    U8(&'a [u8]),
}

impl Values<'_> {
    fn type_name(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::I64(_) => "Int64",
            Values::U8(_) => "UInt8",
        }
    }

    fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::I64(v) => v.len(),
            Values::U8(v) => v.len(),
        }
    }

    fn le_bytes(&self) -> Vec<u8> {
        match self {
            Values::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U8(v) => v.to_vec(),
        }
    }

    /// Item `i` as text.
    fn write_item(&self, s: &mut String, i: usize) {
        match self {
            Values::F64(v) => write!(s, "{:e}", v[i]),
            Values::I64(v) => write!(s, "{}", v[i]),
            Values::U8(v) => write!(s, "{}", v[i]),
        }
        .ok();
    }
}

/// The compressed form of `bytes`: the UInt64 header, then the blocks.
pub fn compress(bytes: &[u8]) -> Vec<u8> {
    let one = |chunk: &[u8]| {
        // NOTE: level 1 (fastest): frames are written while the run waits, so seconds count
        // more than the last bytes.
        let mut e = ZlibEncoder::new(Vec::with_capacity(chunk.len() / 2), Compression::fast());
        // Writing into a Vec cannot fail.
        e.write_all(chunk).ok();
        e.finish().unwrap_or_default()
    };
    // A cell's arrays are a few blocks: handing them to the pool costs more than it saves.
    let blocks: Vec<Vec<u8>> = if bytes.len() > PARALLEL_FROM {
        bytes.par_chunks(BLOCK).map(one).collect()
    } else {
        bytes.chunks(BLOCK).map(one).collect()
    };
    let last = bytes.len() % BLOCK;
    let mut out =
        Vec::with_capacity(8 * (3 + blocks.len()) + blocks.iter().map(Vec::len).sum::<usize>());
    for w in [blocks.len(), BLOCK, last] {
        out.extend_from_slice(&(w as u64).to_le_bytes());
    }
    for b in &blocks {
        out.extend_from_slice(&(b.len() as u64).to_le_bytes());
    }
    for b in blocks {
        out.extend_from_slice(&b);
    }
    out
}

/// A VTK XML document being written: the XML text and, in binary, the appended section.
#[derive(Debug)]
pub struct Document {
    format: VtkFormat,
    xml: String,
    appended: Vec<u8>,
}

impl Document {
    /// A document of data set type `kind` (`"PolyData"`, `"ImageData"`).
    pub fn new(kind: &str, format: VtkFormat) -> Self {
        let compressor = match format {
            VtkFormat::Binary => " compressor=\"vtkZLibDataCompressor\"",
            VtkFormat::Ascii => "",
        };
        let xml = format!(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"{kind}\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\"{compressor}>\n"
        );
        Self {
            format,
            xml,
            appended: Vec::new(),
        }
    }

    /// Appends one line of XML (indentation and tag as given).
    pub fn line(&mut self, text: &str) {
        self.xml.push_str(text);
        self.xml.push('\n');
    }

    /// A `DataArray` called `name` of `components` components per tuple.
    pub fn array(&mut self, indent: &str, name: &str, components: usize, values: Values<'_>) {
        let ty = values.type_name();
        let comps = if components > 1 {
            format!(" NumberOfComponents=\"{components}\"")
        } else {
            String::new()
        };
        match self.format {
            VtkFormat::Binary => {
                writeln!(
                    self.xml,
                    "{indent}<DataArray type=\"{ty}\" Name=\"{name}\"{comps} format=\"appended\" offset=\"{}\"/>",
                    self.appended.len()
                )
                .ok();
                let packed = compress(&values.le_bytes());
                self.appended.extend_from_slice(&packed);
            }
            VtkFormat::Ascii => {
                writeln!(
                    self.xml,
                    "{indent}<DataArray type=\"{ty}\" Name=\"{name}\"{comps} format=\"ascii\">"
                )
                .ok();
                let per_line = components.max(1);
                for start in (0..values.len()).step_by(per_line) {
                    self.xml.push_str(indent);
                    self.xml.push(' ');
                    for i in start..(start + per_line).min(values.len()) {
                        self.xml.push(' ');
                        values.write_item(&mut self.xml, i);
                    }
                    self.xml.push('\n');
                }
                writeln!(self.xml, "{indent}</DataArray>").ok();
            }
        }
    }

    /// A string `Array` (field data), as VTK writes one in ASCII.
    pub fn string_array(&mut self, indent: &str, name: &str, strings: &[String]) {
        writeln!(
            self.xml,
            "{indent}<Array type=\"String\" Name=\"{name}\" NumberOfTuples=\"{}\" format=\"ascii\">",
            strings.len()
        )
        .ok();
        for s in strings {
            self.xml.push_str(indent);
            self.xml.push(' ');
            for b in s.bytes() {
                write!(self.xml, " {}", b as i8).ok();
            }
            self.xml.push_str(" 0\n");
        }
        writeln!(self.xml, "{indent}</Array>").ok();
    }

    /// The file's bytes: the XML, the appended section (binary only) and the closing tag.
    pub fn finish(mut self) -> Vec<u8> {
        if self.format == VtkFormat::Binary {
            self.xml.push_str("  <AppendedData encoding=\"raw\">\n   _");
            let mut bytes = self.xml.into_bytes();
            bytes.extend_from_slice(&self.appended);
            bytes.extend_from_slice(b"\n  </AppendedData>\n</VTKFile>\n");
            bytes
        } else {
            self.xml.push_str("</VTKFile>\n");
            self.xml.into_bytes()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flate2::read::ZlibDecoder;
    use std::io::Read as _;

    /// Decodes one compressed array as VTK's reader does.
    fn decompress(data: &[u8]) -> Vec<u8> {
        let word = |i: usize| u64::from_le_bytes(data[8 * i..8 * i + 8].try_into().unwrap());
        let (n, block, last) = (word(0) as usize, word(1) as usize, word(2) as usize);
        assert_eq!(block, BLOCK);
        let mut at = 8 * (3 + n);
        let mut out = Vec::new();
        for b in 0..n {
            let size = word(3 + b) as usize;
            let mut chunk = Vec::new();
            ZlibDecoder::new(&data[at..at + size])
                .read_to_end(&mut chunk)
                .unwrap();
            let expected = if b + 1 == n && last != 0 { last } else { block };
            assert_eq!(chunk.len(), expected);
            out.extend(chunk);
            at += size;
        }
        assert_eq!(at, data.len());
        out
    }

    #[test]
    fn compressed_blocks_read_back_to_the_bytes_for_whole_and_partial_last_blocks() {
        for len in [0, 1, BLOCK, 3 * BLOCK + 17, PARALLEL_FROM + 5] {
            let bytes: Vec<u8> = (0..len).map(|i| (i * 7 % 251) as u8).collect();
            assert_eq!(decompress(&compress(&bytes)), bytes, "{len} bytes");
        }
    }

    #[test]
    fn compression_gives_the_same_bytes_for_one_and_two_threads() {
        let x: Vec<f64> = (0..200_000).map(|i| (i as f64).sin()).collect();
        let bytes = Values::F64(&x).le_bytes();
        let with = |k| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .unwrap()
                .install(|| compress(&bytes))
        };
        assert_eq!(with(1), with(2));
    }

    #[test]
    fn an_appended_array_is_found_at_its_offset_after_the_underscore() {
        let mut d = Document::new("PolyData", VtkFormat::Binary);
        d.array("  ", "a", 1, Values::I64(&[1, 2, 3]));
        d.array("  ", "b", 3, Values::F64(&[0.5, -1.0, 2.0]));
        let file = d.finish();
        let text = String::from_utf8_lossy(&file);
        let offset: usize = text
            .split("Name=\"b\" NumberOfComponents=\"3\" format=\"appended\" offset=\"")
            .nth(1)
            .and_then(|s| s.split('"').next())
            .unwrap()
            .parse()
            .unwrap();
        let mark = "<AppendedData encoding=\"raw\">\n   _";
        let start = text.find(mark).unwrap() + mark.len();
        let end = file.len() - b"\n  </AppendedData>\n</VTKFile>\n".len();
        let b = decompress(&file[start + offset..end]);
        let values: Vec<f64> = b
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(values, [0.5, -1.0, 2.0]);
    }
}
