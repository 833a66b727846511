//! DARE's PNG map format.
//!
//! A map file is an 8-bit greyscale PNG: 127 obstacle, 195 free, 208 start block (free too).
//! Loading follows DARE's `import_ground_truth` exactly: a 2 x 2 min-pool (obstacle wins), then
//! free = value > 150, and the start cell is the 11th (index 10) cell of value 208 in row-major
//! order of the pooled map. DARE's 500 x 500 px files become 250 x 250 cells (100 m); 700 x 700
//! px files 350 x 350 cells (140 m). Any even size from 20 to 8192 px per side is accepted.

use std::io::BufWriter;
use std::path::Path;

use crate::error::MapError;
use crate::grid::{Cell, CellXY, OccupancyGrid, WorldFrame};

/// Pixel value of obstacles.
pub const PIXEL_OCCUPIED: u8 = 127;
/// Pixel value of free space.
pub const PIXEL_FREE: u8 = 195;
/// Pixel value of the start block.
pub const PIXEL_START: u8 = 208;
/// Pixels above this value are free.
pub const FREE_THRESHOLD: u8 = 150;
/// DARE's start rule: the start is the start-block cell with this row-major rank.
pub const START_RANK: usize = 10;
/// Smallest accepted image side in pixels.
pub const MIN_SIDE_PX: u32 = 20;
/// Largest accepted image side in pixels.
pub const MAX_SIDE_PX: u32 = 8192;
/// The largest map file read: an uncompressed PNG of the largest map, twice over.
pub const MAX_FILE_BYTES: u64 = 2 * (MAX_SIDE_PX as u64 + 1) * MAX_SIDE_PX as u64;
/// The eight bytes every PNG file starts with.
const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

/// A ground-truth map: the pooled occupancy grid, its start block and start cell.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MapFile {
    /// Ground truth, one cell per 2 x 2 pixels.
    pub truth: OccupancyGrid,
    /// Row-major indices of the start-block cells (value 208 after pooling), sorted.
    pub start_block: Vec<u32>,
    /// The start cell (DARE's rule) and world origin.
    pub start: CellXY,
}

impl MapFile {
    /// A map from a ground truth and its start block (row-major cell indices). The start is the
    /// block's cell of rank 10, as when the map is read back from its PNG; `None` when the block
    /// has fewer than 11 cells or holds an obstacle.
    pub fn new(truth: OccupancyGrid, mut start_block: Vec<u32>) -> Option<Self> {
        start_block.sort_unstable();
        start_block.dedup();
        let &s = start_block.get(START_RANK)?;
        if start_block
            .iter()
            .any(|&i| truth.get_index(i as usize) != Cell::Free)
        {
            return None;
        }
        let start = truth.cell_at(s as usize);
        Some(Self {
            truth,
            start_block,
            start,
        })
    }

    /// The world frame (origin at the start cell).
    pub fn frame(&self) -> WorldFrame {
        WorldFrame { start: self.start }
    }

    /// Reads a map file; every failure names the file.
    pub fn read(path: &Path) -> Result<Self, MapError> {
        use std::io::Read;
        let io = |error: std::io::Error| MapError::Io {
            path: path.into(),
            error,
        };
        let not_png = |reason: String| MapError::NotPng {
            path: path.into(),
            reason,
        };
        // The kind, size and signature first: a FIFO would block, and a huge (sparse) file
        // would be read whole before the decoder looked at its first bytes.
        let meta = std::fs::metadata(path).map_err(io)?;
        if !meta.is_file() {
            return Err(not_png("not a regular file".into()));
        }
        if meta.len() > MAX_FILE_BYTES {
            return Err(not_png(format!(
                "{} bytes; a map file is at most {MAX_FILE_BYTES}",
                meta.len()
            )));
        }
        let mut file = std::fs::File::open(path).map_err(io)?;
        let mut bytes = vec![0u8; 8];
        file.read_exact(&mut bytes)
            .map_err(|_| not_png("shorter than a PNG signature".into()))?;
        if bytes != PNG_SIGNATURE {
            return Err(not_png("no PNG signature".into()));
        }
        file.take(MAX_FILE_BYTES)
            .read_to_end(&mut bytes)
            .map_err(io)?;
        Self::decode(&bytes, path)
    }

    /// Decodes PNG bytes; `path` only names the source in errors.
    pub fn decode(bytes: &[u8], path: &Path) -> Result<Self, MapError> {
        let not_png = |e: png::DecodingError| MapError::NotPng {
            path: path.into(),
            reason: e.to_string(),
        };
        let mut decoder = png::Decoder::new(std::io::Cursor::new(bytes));
        decoder.set_transformations(png::Transformations::IDENTITY);
        let mut reader = decoder.read_info().map_err(not_png)?;
        let info = reader.info();
        let (width, height) = (info.width, info.height);
        if info.color_type != png::ColorType::Grayscale || info.bit_depth != png::BitDepth::Eight {
            return Err(MapError::PixelFormat {
                path: path.into(),
                found: format!("{:?} at {} bits", info.color_type, info.bit_depth as u8),
            });
        }
        let side_ok = |s: u32| s.is_multiple_of(2) && (MIN_SIDE_PX..=MAX_SIDE_PX).contains(&s);
        if !side_ok(width) || !side_ok(height) {
            return Err(MapError::Size {
                path: path.into(),
                width,
                height,
                min: MIN_SIDE_PX,
                max: MAX_SIDE_PX,
            });
        }
        let mut pixels = vec![
            0u8;
            reader
                .output_buffer_size()
                .ok_or_else(|| MapError::NotPng {
                    path: path.into(),
                    reason: "image too large".into(),
                })?
        ];
        let frame = reader.next_frame(&mut pixels).map_err(not_png)?;
        let stride = frame.line_size;
        let (w, h) = (width as usize / 2, height as usize / 2);
        let mut cells = Vec::with_capacity(w * h);
        let mut start_block = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let p = |dy: usize, dx: usize| pixels[(2 * y + dy) * stride + 2 * x + dx];
                let v = p(0, 0).min(p(0, 1)).min(p(1, 0)).min(p(1, 1));
                if v == PIXEL_START {
                    start_block.push((y * w + x) as u32);
                }
                cells.push(if v > FREE_THRESHOLD {
                    Cell::Free
                } else {
                    Cell::Occupied
                });
            }
        }
        let found = start_block.len();
        let truth = OccupancyGrid::from_cells(w, h, cells).expect("w * h cells");
        let map = Self::new(truth, start_block).ok_or(MapError::NoStart {
            path: path.into(),
            found,
        })?;
        map.check_start_not_enclosed(path)?;
        Ok(map)
    }

    fn check_start_not_enclosed(&self, path: &Path) -> Result<(), MapError> {
        let component = self.truth.free_component(self.start);
        let reachable = component.iter().filter(|&&b| b).count();
        let outside_block = component
            .iter()
            .enumerate()
            .any(|(i, &b)| b && self.start_block.binary_search(&(i as u32)).is_err());
        if outside_block {
            Ok(())
        } else {
            Err(MapError::EnclosedStart {
                path: path.into(),
                x: self.start.x,
                y: self.start.y,
                reachable,
            })
        }
    }

    /// The map as DARE-format pixels (each cell becomes 2 x 2 px), row-major, with its size.
    pub fn to_pixels(&self) -> (u32, u32, Vec<u8>) {
        let (w, h) = (self.truth.width(), self.truth.height());
        let mut px = vec![PIXEL_OCCUPIED; 4 * w * h];
        for (i, &c) in self.truth.cells().iter().enumerate() {
            let v = if c == Cell::Free {
                PIXEL_FREE
            } else {
                PIXEL_OCCUPIED
            };
            set_block(&mut px, w, i, v);
        }
        for &i in &self.start_block {
            set_block(&mut px, w, i as usize, PIXEL_START);
        }
        (2 * w as u32, 2 * h as u32, px)
    }

    /// Writes the map as a DARE-format PNG. The file is written next to `path` and renamed into
    /// place, so an existing good file is never left half-written.
    pub fn write(&self, path: &Path) -> Result<(), MapError> {
        let io = |error| MapError::Io {
            path: path.into(),
            error,
        };
        let (width, height, px) = self.to_pixels();
        let tmp = path.with_extension("png.partial");
        {
            let file = std::fs::File::create(&tmp).map_err(io)?;
            let mut enc = png::Encoder::new(BufWriter::new(file), width, height);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Eight);
            let to_io = |e: png::EncodingError| io(std::io::Error::other(e.to_string()));
            let mut writer = enc.write_header().map_err(to_io)?;
            writer.write_image_data(&px).map_err(to_io)?;
            writer.finish().map_err(to_io)?;
        }
        std::fs::rename(&tmp, path).map_err(io)
    }
}

fn set_block(px: &mut [u8], w: usize, cell: usize, v: u8) {
    let (x, y) = (cell % w, cell / w);
    let stride = 2 * w;
    for dy in 0..2 {
        for dx in 0..2 {
            px[(2 * y + dy) * stride + 2 * x + dx] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small_map() -> MapFile {
        let mut g = OccupancyGrid::filled(30, 20, Cell::Occupied);
        for y in 2..18 {
            for x in 2..28 {
                g.set(CellXY::new(x, y), Cell::Free);
            }
        }
        let block: Vec<u32> = (5..9)
            .flat_map(|y| (5..9).map(move |x| (y * 30 + x) as u32))
            .collect();
        MapFile::new(g, block).unwrap()
    }

    #[test]
    fn huge_sparse_foreign_and_special_files_are_refused_before_they_are_read() {
        let dir = std::env::temp_dir().join(format!("pcdp-map-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let err = |p: &Path| MapFile::read(p).unwrap_err().to_string();
        // 100 GB on disk, nothing allocated: refused by its size, at once.
        let huge = dir.join("huge.png");
        std::fs::File::create(&huge)
            .unwrap()
            .set_len(100 << 30)
            .unwrap();
        let e = err(&huge);
        assert!(e.contains("huge.png") && e.contains("at most"), "{e}");
        // Within the size limit but not a PNG: refused by its first 8 bytes.
        let foreign = dir.join("foreign.png");
        std::fs::File::create(&foreign)
            .unwrap()
            .set_len(50 << 20)
            .unwrap();
        let e = err(&foreign);
        assert!(
            e.contains("foreign.png") && e.contains("no PNG signature"),
            "{e}"
        );
        let short = dir.join("short.png");
        std::fs::write(&short, b"\x89PN").unwrap();
        assert!(err(&short).contains("shorter than a PNG signature"));
        assert!(err(&dir).contains("not a regular file"));
        #[cfg(unix)]
        {
            let fifo = dir.join("fifo.png");
            let made = std::process::Command::new("mkfifo").arg(&fifo).status();
            if made.is_ok_and(|s| s.success()) {
                assert!(err(&fifo).contains("not a regular file"));
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn png_round_trip_keeps_truth_and_start() {
        let dir = std::env::temp_dir().join(format!("pcdp-map-rt-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("m.png");
        let m = small_map();
        // Rank 10 of a 4-wide block starting at (5, 5): row 2, column 2.
        assert_eq!(m.start, CellXY::new(7, 7));
        m.write(&path).unwrap();
        let back = MapFile::read(&path).unwrap();
        assert_eq!(back, m);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn min_pool_lets_obstacles_win() {
        let m = small_map();
        let (w, h, mut px) = m.to_pixels();
        // One obstacle pixel inside a free 2 x 2 block makes the cell an obstacle.
        px[(2 * 10) * w as usize + 2 * 12 + 1] = PIXEL_OCCUPIED;
        let bytes = encode(w, h, &px);
        let back = MapFile::decode(&bytes, Path::new("x.png")).unwrap();
        assert_eq!(back.truth.get(CellXY::new(12, 10)), Some(Cell::Occupied));
        assert_eq!(back.truth.get(CellXY::new(13, 10)), Some(Cell::Free));
    }

    #[test]
    fn bad_inputs_are_clear_errors_naming_the_file() {
        let p = Path::new("bad/map.png");
        let e = MapFile::decode(b"not a png at all", p).unwrap_err();
        assert!(
            matches!(e, MapError::NotPng { .. }) && e.to_string().contains("bad/map.png"),
            "{e}"
        );

        let m = small_map();
        let (w, h, px) = m.to_pixels();
        // No start block.
        let no_start: Vec<u8> = px
            .iter()
            .map(|&v| if v == PIXEL_START { PIXEL_FREE } else { v })
            .collect();
        let e = MapFile::decode(&encode(w, h, &no_start), p).unwrap_err();
        assert!(matches!(e, MapError::NoStart { found: 0, .. }), "{e}");
        // Start enclosed by walls.
        let mut walled = OccupancyGrid::filled(30, 20, Cell::Occupied);
        for y in 5..9 {
            for x in 5..9 {
                walled.set(CellXY::new(x, y), Cell::Free);
            }
        }
        walled.set(CellXY::new(20, 15), Cell::Free);
        let m2 = MapFile {
            truth: walled,
            ..m.clone()
        };
        let (w2, h2, px2) = m2.to_pixels();
        let e = MapFile::decode(&encode(w2, h2, &px2), p).unwrap_err();
        assert!(
            matches!(e, MapError::EnclosedStart { reachable: 16, .. }),
            "{e}"
        );
        // Odd size.
        let e = MapFile::decode(&encode(3, 3, &[195; 9]), p).unwrap_err();
        assert!(matches!(e, MapError::Size { width: 3, .. }), "{e}");
        // Another bit depth.
        let mut buf = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut buf, 40, 40);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Sixteen);
            enc.write_header()
                .unwrap()
                .write_image_data(&[0u8; 3200])
                .unwrap();
        }
        let e = MapFile::decode(&buf, p).unwrap_err();
        assert!(matches!(e, MapError::PixelFormat { .. }), "{e}");
        // Missing file.
        let e = MapFile::read(Path::new("/nonexistent/dir/42.png")).unwrap_err();
        assert!(
            matches!(e, MapError::Io { .. }) && e.to_string().contains("42.png"),
            "{e}"
        );
    }

    fn encode(w: u32, h: u32, px: &[u8]) -> Vec<u8> {
        let mut buf = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut buf, w, h);
            enc.set_color(png::ColorType::Grayscale);
            enc.set_depth(png::BitDepth::Eight);
            enc.write_header().unwrap().write_image_data(px).unwrap();
        }
        buf
    }
}
