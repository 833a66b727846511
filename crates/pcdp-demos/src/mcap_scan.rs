//! The records of an MCAP file, walked with every length read from the file checked against
//! the bytes that remain before anything is allocated, and every problem placed at a byte
//! offset.
//!
//! [`walk`] reads the data section in file order: channels, metadata records and messages (in
//! chunks or not) are handed to a callback; the summary section after `DataEnd` is only framed.
//! Reading stops at the first damaged record (cut, lengths that run past the end, a chunk that
//! does not decompress to its size or checksum, a missing footer or end magic); the
//! [`Damage`] says where. Each message comes with an upper bound of the decompressed bytes the
//! rest of the file can still deliver, so a reader can check counts that describe later
//! messages against it.

use std::collections::BTreeMap;
use std::io::Read;

/// The MCAP magic, at both ends of a file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Bytes of a record's opcode and length.
const FRAME: usize = 9;
/// Largest ratio of decompressed to compressed bytes of zstd (a 128 KiB block of one repeated
/// byte takes 4 bytes), and slack for a frame header.
const ZSTD_MAX_RATIO: u64 = 32_768;
const ZSTD_SLACK: u64 = 1024;

mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const METADATA: u8 = 0x0c;
    pub const DATA_END: u8 = 0x0f;
}

/// Where and why reading stopped early.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Damage {
    /// Byte offset in the file of the damaged (or missing) record.
    pub offset: u64,
    /// What is wrong.
    pub problem: String,
}

/// One thing found in the data section.
#[derive(Debug)]
pub enum Event<'a> {
    /// A channel record.
    Channel {
        /// Channel id.
        id: u16,
        /// Topic.
        topic: String,
        /// Channel metadata.
        metadata: BTreeMap<String, String>,
    },
    /// A metadata record.
    Metadata {
        /// Record name.
        name: String,
        /// Its key-value pairs.
        metadata: BTreeMap<String, String>,
    },
    /// A message.
    Message {
        /// Channel id.
        channel: u16,
        /// Message payload.
        data: &'a [u8],
        /// Byte offset in the file of the record holding it (the chunk for chunked messages).
        offset: u64,
        /// At most this many decompressed record bytes follow this message in the file.
        capacity_after: u64,
    },
}

/// How a walk ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Walk {
    /// The first damage, if reading stopped early.
    pub damage: Option<Damage>,
    /// Bytes of the file from the damage to its end (0 when undamaged).
    pub skipped_bytes: u64,
}

/// A top-level record: where it starts, its opcode and body.
struct Record<'a> {
    offset: u64,
    opcode: u8,
    body: &'a [u8],
}

/// Walks `bytes` (a file that starts with [`MAGIC`]), calling `on` for each channel, metadata
/// record and message of the data section in file order. An error of `on` ends the walk with
/// that error; damage ends it with [`Walk::damage`] set.
pub fn walk<E>(bytes: &[u8], mut on: impl FnMut(Event<'_>) -> Result<(), E>) -> Result<Walk, E> {
    let (records, framing_damage) = frame(bytes);
    // capacity[k]: decompressed record bytes records k.. can deliver at most.
    let mut capacity = vec![0u64; records.len() + 1];
    for (k, r) in records.iter().enumerate().rev() {
        capacity[k] = capacity[k + 1].saturating_add(record_capacity(r));
    }
    let damaged = |d: Damage| Walk {
        skipped_bytes: (bytes.len() as u64).saturating_sub(d.offset),
        damage: Some(d),
    };
    let mut data_end = false;
    for (k, r) in records.iter().enumerate() {
        let at = |problem: String| Damage {
            offset: r.offset,
            problem,
        };
        if k == 0 && r.opcode != op::HEADER {
            return Ok(damaged(at(format!(
                "record at byte {} is opcode {:#04x}, not the MCAP header",
                r.offset, r.opcode
            ))));
        }
        if data_end {
            if r.opcode == op::FOOTER {
                let end = r.offset as usize + FRAME + r.body.len();
                let rest = &bytes[end..];
                if rest != MAGIC {
                    return Ok(damaged(Damage {
                        offset: end as u64,
                        problem: format!(
                            "{} bytes after the footer at byte {end} instead of the MCAP end magic",
                            rest.len()
                        ),
                    }));
                }
                return Ok(Walk {
                    damage: None,
                    skipped_bytes: 0,
                });
            }
            continue;
        }
        match r.opcode {
            op::DATA_END => data_end = true,
            op::FOOTER => {
                return Ok(damaged(at(format!(
                    "footer at byte {} before the data end record",
                    r.offset
                ))));
            }
            op::CHANNEL | op::METADATA => match parse_small(r.opcode, r.body) {
                Ok(event) => on(event)?,
                Err(problem) => return Ok(damaged(at(format!("byte {}: {problem}", r.offset)))),
            },
            op::MESSAGE => match message(r.body) {
                Ok((channel, data)) => on(Event::Message {
                    channel,
                    data,
                    offset: r.offset,
                    capacity_after: capacity[k + 1],
                })?,
                Err(problem) => return Ok(damaged(at(format!("byte {}: {problem}", r.offset)))),
            },
            op::CHUNK => {
                let content = match decompress_chunk(r.body) {
                    Ok(c) => c,
                    Err(problem) => {
                        return Ok(damaged(at(format!(
                            "chunk at byte {}: {problem}",
                            r.offset
                        ))));
                    }
                };
                if let Some(problem) = walk_chunk(&content, r.offset, capacity[k + 1], &mut on)? {
                    return Ok(damaged(at(format!(
                        "chunk at byte {}: {problem}",
                        r.offset
                    ))));
                }
            }
            _ => {}
        }
    }
    Ok(damaged(framing_damage.unwrap_or_else(|| Damage {
        offset: bytes.len() as u64,
        problem: if data_end {
            format!("file ends at byte {} before the footer", bytes.len())
        } else {
            format!(
                "file ends at byte {} before the data end record",
                bytes.len()
            )
        },
    })))
}

/// The top-level records up to the end or the first record that runs past it.
fn frame(bytes: &[u8]) -> (Vec<Record<'_>>, Option<Damage>) {
    let mut records = Vec::new();
    let mut at = MAGIC.len();
    loop {
        let rest = bytes.len() - at;
        if rest == 0 {
            return (records, None);
        }
        if rest < FRAME {
            return (
                records,
                Some(Damage {
                    offset: at as u64,
                    problem: format!("file ends at byte {} inside a record header", bytes.len()),
                }),
            );
        }
        let opcode = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + FRAME].try_into().expect("8 bytes"));
        if len > (rest - FRAME) as u64 {
            return (
                records,
                Some(Damage {
                    offset: at as u64,
                    problem: format!(
                        "record at byte {at} claims {len} bytes but only {} remain",
                        rest - FRAME
                    ),
                }),
            );
        }
        let len = len as usize;
        records.push(Record {
            offset: at as u64,
            opcode,
            body: &bytes[at + FRAME..at + FRAME + len],
        });
        at += FRAME + len;
        if opcode == op::FOOTER {
            // The end magic (or damage after it) is checked by the walk.
            return (records, None);
        }
    }
}

/// Upper bound of the decompressed record bytes a top-level record delivers.
fn record_capacity(r: &Record<'_>) -> u64 {
    match r.opcode {
        op::CHUNK => match chunk_header(r.body) {
            Ok(h) => h
                .uncompressed_size
                .min(max_decompressed(&h.compression, h.records.len())),
            Err(_) => 0,
        },
        _ => (FRAME + r.body.len()) as u64,
    }
}

fn max_decompressed(compression: &str, compressed: usize) -> u64 {
    match compression {
        "" => compressed as u64,
        _ => (compressed as u64)
            .saturating_mul(ZSTD_MAX_RATIO)
            .saturating_add(ZSTD_SLACK),
    }
}

struct ChunkHeader<'a> {
    uncompressed_size: u64,
    uncompressed_crc: u32,
    compression: String,
    records: &'a [u8],
}

fn chunk_header(body: &[u8]) -> Result<ChunkHeader<'_>, String> {
    let mut c = Cursor::new(body);
    c.u64()?; // message start time
    c.u64()?; // message end time
    let uncompressed_size = c.u64()?;
    let uncompressed_crc = c.u32()?;
    let compression = c.string()?;
    let len = c.u64()?;
    let records = c.take(len)?;
    Ok(ChunkHeader {
        uncompressed_size,
        uncompressed_crc,
        compression,
        records,
    })
}

/// The decompressed records of a chunk, checked against its size and checksum.
fn decompress_chunk(body: &[u8]) -> Result<Vec<u8>, String> {
    let h = chunk_header(body)?;
    let bound = max_decompressed(&h.compression, h.records.len());
    if h.uncompressed_size > bound {
        return Err(format!(
            "claims {} decompressed bytes, more than its {} compressed bytes can hold",
            h.uncompressed_size,
            h.records.len()
        ));
    }
    let content = match h.compression.as_str() {
        "" => h.records.to_vec(),
        "zstd" => {
            // Grown as bytes arrive: the claimed size only limits how many are taken.
            let mut out =
                Vec::with_capacity((h.uncompressed_size as usize).min(h.records.len() * 8));
            zstd::stream::read::Decoder::with_buffer(h.records)
                .and_then(|d| d.take(h.uncompressed_size + 1).read_to_end(&mut out))
                .map_err(|e| format!("does not decompress: {e}"))?;
            out
        }
        other => return Err(format!("compression {other:?} is not supported")),
    };
    if content.len() as u64 != h.uncompressed_size {
        return Err(format!(
            "decompresses to {} bytes instead of {}",
            content.len(),
            h.uncompressed_size
        ));
    }
    if h.uncompressed_crc != 0 && crc32fast::hash(&content) != h.uncompressed_crc {
        return Err("checksum of the decompressed records does not match".into());
    }
    Ok(content)
}

/// Walks the records of a decompressed chunk; returns the damage, if any.
fn walk_chunk<E>(
    content: &[u8],
    offset: u64,
    after: u64,
    on: &mut impl FnMut(Event<'_>) -> Result<(), E>,
) -> Result<Option<String>, E> {
    let mut at = 0;
    while at < content.len() {
        let rest = content.len() - at;
        if rest < FRAME {
            return Ok(Some(format!(
                "decompressed byte {at}: cut inside a record header"
            )));
        }
        let opcode = content[at];
        let len = u64::from_le_bytes(content[at + 1..at + FRAME].try_into().expect("8 bytes"));
        if len > (rest - FRAME) as u64 {
            return Ok(Some(format!(
                "decompressed byte {at}: record claims {len} bytes but only {} remain",
                rest - FRAME
            )));
        }
        let body = &content[at + FRAME..at + FRAME + len as usize];
        at += FRAME + len as usize;
        let parsed = match opcode {
            op::CHANNEL | op::METADATA => parse_small(opcode, body).map(Some),
            op::MESSAGE => message(body).map(|(channel, data)| {
                Some(Event::Message {
                    channel,
                    data,
                    offset,
                    capacity_after: (content.len() - at) as u64 + after,
                })
            }),
            _ => Ok(None),
        };
        match parsed {
            Ok(Some(event)) => on(event)?,
            Ok(None) => {}
            Err(problem) => return Ok(Some(format!("decompressed byte {at}: {problem}"))),
        }
    }
    Ok(None)
}

fn message(body: &[u8]) -> Result<(u16, &[u8]), String> {
    let mut c = Cursor::new(body);
    let channel = c.u16()?;
    c.u32()?; // sequence
    c.u64()?; // log time
    c.u64()?; // publish time
    Ok((channel, c.rest()))
}

fn parse_small(opcode: u8, body: &[u8]) -> Result<Event<'static>, String> {
    let mut c = Cursor::new(body);
    if opcode == op::CHANNEL {
        let id = c.u16()?;
        c.u16()?; // schema id
        let topic = c.string()?;
        c.string()?; // message encoding
        let metadata = c.map()?;
        Ok(Event::Channel {
            id,
            topic,
            metadata,
        })
    } else {
        let name = c.string()?;
        let metadata = c.map()?;
        Ok(Event::Metadata { name, metadata })
    }
}

/// A little-endian cursor over a record body; every length is checked against what remains.
struct Cursor<'a> {
    buf: &'a [u8],
}

impl<'a> Cursor<'a> {
    fn new(buf: &'a [u8]) -> Self {
        Self { buf }
    }

    fn take(&mut self, n: u64) -> Result<&'a [u8], String> {
        if n > self.buf.len() as u64 {
            return Err(format!(
                "a field claims {n} bytes but the record has {} left",
                self.buf.len()
            ));
        }
        let (head, tail) = self.buf.split_at(n as usize);
        self.buf = tail;
        Ok(head)
    }

    fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.buf)
    }

    fn u16(&mut self) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.take(2)?.try_into().expect("2")))
    }

    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4")))
    }

    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().expect("8")))
    }

    fn string(&mut self) -> Result<String, String> {
        let len = self.u32()?;
        let bytes = self.take(u64::from(len))?;
        String::from_utf8(bytes.to_vec()).map_err(|_| "a string is not UTF-8".to_string())
    }

    fn map(&mut self) -> Result<BTreeMap<String, String>, String> {
        let len = self.u32()?;
        let mut inner = Cursor::new(self.take(u64::from(len))?);
        let mut out = BTreeMap::new();
        while !inner.buf.is_empty() {
            let k = inner.string()?;
            let v = inner.string()?;
            out.insert(k, v);
        }
        Ok(out)
    }
}
