//! TensorBoard event files, written directly: each record is
//! `u64 length (LE) | u32 masked CRC32C of the length | data | u32 masked
//! CRC32C of the data`, and each data block is a serialised `tensorflow.Event`
//! protobuf. Only the fields needed for scalars are written:
//!
//! ```text
//! Event   { double wall_time = 1; int64 step = 2; string file_version = 3; Summary summary = 5; }
//! Summary { repeated Value value = 1; }
//! Value   { string tag = 1; float simple_value = 2; }
//! ```

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), bitwise-table form.
pub fn crc32c(data: &[u8]) -> u32 {
    static TABLE: std::sync::OnceLock<[u32; 256]> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        let mut t = [0u32; 256];
        for (i, e) in t.iter_mut().enumerate() {
            let mut c = i as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 {
                    0x82F6_3B78 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
            *e = c;
        }
        t
    });
    let mut crc = !0u32;
    for &b in data {
        crc = table[((crc ^ u32::from(b)) & 0xff) as usize] ^ (crc >> 8);
    }
    !crc
}

/// The masked CRC TensorFlow's record format stores.
pub fn masked_crc(data: &[u8]) -> u32 {
    let c = crc32c(data);
    (c.rotate_right(15)).wrapping_add(0xa282_ead8)
}

fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn len_field(tag: u8, bytes: &[u8], out: &mut Vec<u8>) {
    out.push(tag);
    varint(bytes.len() as u64, out);
    out.extend_from_slice(bytes);
}

/// Serialises an `Event` carrying scalar summaries.
pub fn scalar_event(wall_time: f64, step: i64, scalars: &[(&str, f32)]) -> Vec<u8> {
    let mut summary = Vec::new();
    for (tag, value) in scalars {
        let mut v = Vec::new();
        len_field(0x0a, tag.as_bytes(), &mut v);
        v.push(0x15);
        v.extend_from_slice(&value.to_le_bytes());
        len_field(0x0a, &v, &mut summary);
    }
    let mut e = Vec::new();
    e.push(0x09);
    e.extend_from_slice(&wall_time.to_le_bytes());
    e.push(0x10);
    varint(step as u64, &mut e);
    len_field(0x2a, &summary, &mut e);
    e
}

/// Serialises an `Event` carrying `SessionLog { status: START }` at `step`.
/// TensorBoard takes every such event after a run's first as a restart and
/// drops the run's earlier events whose step is `step` or later.
pub fn session_start_event(wall_time: f64, step: i64) -> Vec<u8> {
    let mut e = Vec::new();
    e.push(0x09);
    e.extend_from_slice(&wall_time.to_le_bytes());
    e.push(0x10);
    varint(step as u64, &mut e);
    // session_log (field 7) { status (field 1) = START (1) }.
    len_field(0x3a, &[0x08, 0x01], &mut e);
    e
}

fn version_event(wall_time: f64) -> Vec<u8> {
    let mut e = Vec::new();
    e.push(0x09);
    e.extend_from_slice(&wall_time.to_le_bytes());
    len_field(0x1a, b"brain.Event:2", &mut e);
    e
}

/// Frames one record.
pub fn record(data: &[u8]) -> Vec<u8> {
    let len = (data.len() as u64).to_le_bytes();
    let mut out = Vec::with_capacity(data.len() + 16);
    out.extend_from_slice(&len);
    out.extend_from_slice(&masked_crc(&len).to_le_bytes());
    out.extend_from_slice(data);
    out.extend_from_slice(&masked_crc(data).to_le_bytes());
    out
}

/// Reads the record that starts at byte `i`: its data and where the next
/// one starts, or what is wrong with it.
fn record_at(bytes: &[u8], i: usize) -> Result<(&[u8], usize), String> {
    if bytes.len() - i < 12 {
        return Err(format!("truncated record header at byte {i}"));
    }
    let len_bytes = &bytes[i..i + 8];
    let len = u64::from_le_bytes(len_bytes.try_into().expect("8 bytes")) as usize;
    let crc = u32::from_le_bytes(bytes[i + 8..i + 12].try_into().expect("4 bytes"));
    if crc != masked_crc(len_bytes) {
        return Err(format!("bad length CRC at byte {i}"));
    }
    let start = i + 12;
    if bytes.len() - start < len.saturating_add(4) {
        return Err(format!("truncated record at byte {i}"));
    }
    let data = &bytes[start..start + len];
    let crc = u32::from_le_bytes(
        bytes[start + len..start + len + 4]
            .try_into()
            .expect("4 bytes"),
    );
    if crc != masked_crc(data) {
        return Err(format!("bad data CRC at byte {i}"));
    }
    Ok((data, start + len + 4))
}

/// Splits a file into its records, checking both CRCs.
pub fn read_records(bytes: &[u8]) -> Result<Vec<Vec<u8>>, String> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let (data, next) = record_at(bytes, i)?;
        out.push(data.to_vec());
        i = next;
    }
    Ok(out)
}

/// The length of the longest prefix of `bytes` made of whole records with
/// good CRCs (a file that another process is appending to may end in part
/// of a record).
pub fn whole_records_len(bytes: &[u8]) -> usize {
    let mut i = 0;
    while let Ok((_, next)) = record_at(bytes, i) {
        i = next;
    }
    i
}

/// Appends scalar events to one `events.out.tfevents.*` file.
pub struct EventWriter {
    path: PathBuf,
    out: BufWriter<File>,
}

fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

impl EventWriter {
    /// Creates a new event file in `dir` (TensorBoard reads every file of a
    /// folder, so a resumed run simply adds one).
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let t = now();
        let mut n = 0;
        let path = loop {
            let p = dir.join(format!("events.out.tfevents.{}.explorllm.{n}", t as u64));
            if !p.exists() {
                break p;
            }
            n += 1;
        };
        let mut out = BufWriter::new(File::create(&path)?);
        out.write_all(&record(&version_event(t)))?;
        out.flush()?;
        Ok(EventWriter { path, out })
    }

    /// Marks a session start at `step`: write it at step 0 when a run
    /// starts and at the first step not covered by the checkpoint when it
    /// resumes, so that TensorBoard discards what the interrupted session
    /// logged after its checkpoint instead of drawing it twice.
    pub fn session_start(&mut self, step: u64) -> std::io::Result<()> {
        self.out
            .write_all(&record(&session_start_event(now(), step as i64)))?;
        self.out.flush()
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes scalars at `step`.
    pub fn scalars(&mut self, step: u64, scalars: &[(&str, f32)]) -> std::io::Result<()> {
        self.out
            .write_all(&record(&scalar_event(now(), step as i64, scalars)))
    }

    /// Flushes to disk.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_matches_the_standard_check_value() {
        // The CRC-32C check value of "123456789" (RFC 3720 / iSCSI).
        assert_eq!(crc32c(b"123456789"), 0xE306_9283);
        assert_eq!(crc32c(b""), 0);
    }

    #[test]
    fn records_round_trip_and_corruption_is_caught() {
        let mut file = Vec::new();
        file.extend(record(&version_event(1.0)));
        file.extend(record(&scalar_event(2.0, 300, &[("train/return", 0.5)])));
        let recs = read_records(&file).unwrap();
        assert_eq!(recs.len(), 2);
        let e = &recs[1];
        assert_eq!(e[0], 0x09);
        assert_eq!(f64::from_le_bytes(e[1..9].try_into().unwrap()), 2.0);
        assert_eq!(&e[9..12], &[0x10, 0xac, 0x02]); // step 300 as a varint
        let tail = &e[e.len() - 4..];
        assert_eq!(f32::from_le_bytes(tail.try_into().unwrap()), 0.5);
        assert_eq!(whole_records_len(&file), file.len());
        let first = record(&version_event(1.0)).len();
        assert_eq!(whole_records_len(&file[..file.len() - 3]), first);
        assert_eq!(whole_records_len(&file[..first + 5]), first);
        let mut bad = file.clone();
        let n = bad.len();
        bad[n - 6] ^= 1;
        assert!(read_records(&bad).is_err());
    }
}
