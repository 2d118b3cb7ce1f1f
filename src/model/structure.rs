//! The voxel structure: bricks as footprints on the stud-cell grid with a layer each, indexed
//! by column so that "which bricks stand over these cells, at or above this layer" is a lookup.
//! Cell (i, j, k) is stud cell i, j of the structure's lattice at layer k. Storage is sparse (a
//! map of occupied columns), so its size follows the number of bricks, never their coordinates.

use std::collections::{BTreeSet, HashMap};

/// A brick's footprint: cells `min[0]..min[0]+size[0]` × `min[1]..min[1]+size[1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Footprint {
    pub min: [i32; 2],
    pub size: [u32; 2],
}

impl Footprint {
    /// One past the last cell on each axis.
    pub fn end(&self) -> [i32; 2] {
        [
            self.min[0] + self.size[0] as i32,
            self.min[1] + self.size[1] as i32,
        ]
    }

    /// Every cell of the footprint, x fastest.
    pub fn cells(&self) -> impl Iterator<Item = [i32; 2]> + '_ {
        let [x0, y0] = self.min;
        let [x1, y1] = self.end();
        (y0..y1).flat_map(move |y| (x0..x1).map(move |x| [x, y]))
    }

    /// Whether the two footprints share at least one cell.
    pub fn overlaps(&self, other: &Footprint) -> bool {
        let (a1, b1) = (self.end(), other.end());
        self.min[0] < b1[0] && other.min[0] < a1[0] && self.min[1] < b1[1] && other.min[1] < a1[1]
    }

    /// The footprint centre in half-cell units (exact for any size).
    pub fn centre_doubled(&self) -> [i64; 2] {
        [
            2 * self.min[0] as i64 + self.size[0] as i64,
            2 * self.min[1] as i64 + self.size[1] as i64,
        ]
    }

    /// The four corners in half-cell units, counter-clockwise from the minimum corner.
    pub fn corners_doubled(&self) -> [[i64; 2]; 4] {
        let [x0, y0] = [2 * self.min[0] as i64, 2 * self.min[1] as i64];
        let [x1, y1] = [2 * self.end()[0] as i64, 2 * self.end()[1] as i64];
        [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
    }
}

/// One brick of a structure: where it stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Placement {
    pub footprint: Footprint,
    pub layer: u32,
}

/// Two bricks claim the same cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Overlap {
    pub first: usize,
    pub second: usize,
    pub cell: [i32; 3],
}

/// Bricks on the voxel grid, with a column index.
#[derive(Debug, Clone)]
pub struct Structure {
    bricks: Vec<Placement>,
    /// Column (i, j) → (layer, brick) sorted by layer; no two entries share a layer.
    columns: HashMap<[i32; 2], Vec<(u32, u32)>>,
}

impl Structure {
    /// Index the placements; fails on the first pair that shares a cell.
    pub fn new(bricks: Vec<Placement>) -> Result<Structure, Overlap> {
        let mut columns: HashMap<[i32; 2], Vec<(u32, u32)>> = HashMap::new();
        for (index, brick) in bricks.iter().enumerate() {
            for cell in brick.footprint.cells() {
                let column = columns.entry(cell).or_default();
                if let Some(&(_, other)) = column.iter().find(|(layer, _)| *layer == brick.layer) {
                    return Err(Overlap {
                        first: other as usize,
                        second: index,
                        cell: [cell[0], cell[1], brick.layer as i32],
                    });
                }
                column.push((brick.layer, index as u32));
            }
        }
        for column in columns.values_mut() {
            column.sort_unstable();
        }
        Ok(Structure { bricks, columns })
    }

    pub fn len(&self) -> usize {
        self.bricks.len()
    }

    pub fn is_empty(&self) -> bool {
        self.bricks.is_empty()
    }

    pub fn bricks(&self) -> &[Placement] {
        &self.bricks
    }

    pub fn brick(&self, index: usize) -> Placement {
        self.bricks[index]
    }

    /// The highest occupied layer (0 when empty).
    pub fn top_layer(&self) -> u32 {
        self.bricks.iter().map(|b| b.layer).max().unwrap_or(0)
    }

    /// Bricks standing over column `cell`, as (layer, brick), by layer.
    pub fn column(&self, cell: [i32; 2]) -> &[(u32, u32)] {
        self.columns.get(&cell).map(Vec::as_slice).unwrap_or(&[])
    }

    /// The brick occupying `cell` at `layer`.
    pub fn owner(&self, cell: [i32; 2], layer: u32) -> Option<usize> {
        self.column(cell)
            .iter()
            .find(|(l, _)| *l == layer)
            .map(|&(_, b)| b as usize)
    }

    /// Bricks with a cell in any of `cells` at a layer in `layers`, sorted, without duplicates.
    pub fn bricks_in_columns(
        &self,
        cells: impl IntoIterator<Item = [i32; 2]>,
        layers: std::ops::RangeInclusive<u32>,
    ) -> Vec<usize> {
        let mut found = BTreeSet::new();
        for cell in cells {
            for &(layer, brick) in self.column(cell) {
                if layers.contains(&layer) {
                    found.insert(brick as usize);
                }
            }
        }
        found.into_iter().collect()
    }

    /// Bricks over any cell of `index`'s footprint in any higher layer.
    pub fn above(&self, index: usize) -> Vec<usize> {
        let b = self.bricks[index];
        self.bricks_in_columns(b.footprint.cells(), b.layer + 1..=u32::MAX)
    }

    /// Bricks of the layer directly below that `index`'s footprint overlaps.
    pub fn below(&self, index: usize) -> Vec<usize> {
        let b = self.bricks[index];
        match b.layer.checked_sub(1) {
            Some(layer) => self.bricks_in_columns(b.footprint.cells(), layer..=layer),
            None => Vec::new(),
        }
    }

    /// Bricks joined to `index` by studs: overlapping it in the layer directly above or below.
    pub fn connected(&self, index: usize) -> Vec<usize> {
        let b = self.bricks[index];
        let mut near = self.below(index);
        near.extend(self.bricks_in_columns(b.footprint.cells(), b.layer + 1..=b.layer + 1));
        near.sort_unstable();
        near
    }

    /// Bricks not joined to the plate (layer 0) through any chain of stud connections, by index.
    pub fn disconnected(&self) -> Vec<usize> {
        let mut reached = vec![false; self.bricks.len()];
        let mut stack: Vec<usize> = (0..self.bricks.len())
            .filter(|&i| self.bricks[i].layer == 0)
            .collect();
        for &i in &stack {
            reached[i] = true;
        }
        while let Some(i) = stack.pop() {
            for j in self.connected(i) {
                if !reached[j] {
                    reached[j] = true;
                    stack.push(j);
                }
            }
        }
        (0..self.bricks.len()).filter(|&i| !reached[i]).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: i32, y: i32, sx: u32, sy: u32, layer: u32) -> Placement {
        Placement {
            footprint: Footprint {
                min: [x, y],
                size: [sx, sy],
            },
            layer,
        }
    }

    #[test]
    fn overlap_is_found_with_its_cell() {
        let err = Structure::new(vec![at(0, 0, 4, 2, 0), at(3, 1, 2, 2, 0)]).unwrap_err();
        assert_eq!((err.first, err.second, err.cell), (0, 1, [3, 1, 0]));
    }

    #[test]
    fn relations_follow_columns() {
        let s = Structure::new(vec![
            at(0, 0, 4, 2, 0),
            at(2, 0, 2, 2, 1),
            at(4, 0, 2, 2, 1),
            at(3, 0, 2, 2, 2),
        ])
        .unwrap();
        assert_eq!(s.above(0), vec![1, 3]);
        assert_eq!(s.below(3), vec![1, 2]);
        assert_eq!(s.connected(1), vec![0, 3]);
        // Brick 2 hangs off brick 3: connected through 3 and 1.
        assert!(s.disconnected().is_empty());
    }

    #[test]
    fn floating_brick_is_disconnected() {
        let s = Structure::new(vec![at(0, 0, 2, 2, 0), at(5, 5, 2, 2, 1)]).unwrap();
        assert_eq!(s.disconnected(), vec![1]);
    }
}
