//! Connected parts of a binary mask: 8-connected components, labelled by
//! runs (each row's runs of set pixels, joined to the overlapping runs of
//! the row above through a union-find), with their bounding boxes and
//! pixel counts. Cost `O(w * h)` plus `O(runs)`.

/// One component: label, bounding box `[x0, y0, x1, y1]` (x1/y1
/// exclusive) and pixel count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Component {
    /// Label in the label plane (1-based; 0 is background).
    pub label: u32,
    /// Bounding box, x1/y1 exclusive.
    pub bbox: [u32; 4],
    /// Set pixels.
    pub pixels: u32,
}

/// Reusable labelling state.
#[derive(Default, Debug, Clone)]
pub struct Labeller {
    /// Label per pixel after [`Labeller::label`] (0 = unset).
    pub labels: Vec<u32>,
    runs: Vec<Run>,
    parent: Vec<u32>,
}

#[derive(Clone, Copy, Debug)]
struct Run {
    y: u32,
    x0: u32,
    x1: u32, // exclusive
    set: u32,
}

impl Labeller {
    /// Labels the 8-connected components of `mask` (`w x h`, non-zero =
    /// set). Components come out in raster order of their first pixel,
    /// labels `1..=n`.
    pub fn label(&mut self, mask: &[u8], w: usize, h: usize) -> Vec<Component> {
        self.runs.clear();
        self.parent.clear();
        let mut prev_start = 0usize; // first run of the previous row
        for y in 0..h {
            let row = &mask[y * w..(y + 1) * w];
            let row_start = self.runs.len();
            let mut x = 0usize;
            while x < w {
                if row[x] == 0 {
                    x += 1;
                    continue;
                }
                let x0 = x;
                while x < w && row[x] != 0 {
                    x += 1;
                }
                let id = self.runs.len() as u32;
                self.parent.push(id);
                self.runs.push(Run {
                    y: y as u32,
                    x0: x0 as u32,
                    x1: x as u32,
                    set: id,
                });
                // 8-connected: runs of the row above touching [x0-1, x].
                for j in prev_start..row_start {
                    let r = self.runs[j];
                    if r.x1 < x0 as u32 {
                        continue;
                    }
                    if r.x0 > x as u32 {
                        break;
                    }
                    union(&mut self.parent, id, j as u32);
                }
            }
            prev_start = row_start;
        }
        // Resolve sets to compact labels in raster order.
        let mut label_of = vec![0u32; self.runs.len()];
        let mut comps: Vec<Component> = Vec::new();
        for i in 0..self.runs.len() {
            let root = find(&mut self.parent, i as u32) as usize;
            if label_of[root] == 0 {
                comps.push(Component {
                    label: comps.len() as u32 + 1,
                    bbox: [u32::MAX, u32::MAX, 0, 0],
                    pixels: 0,
                });
                label_of[root] = comps.len() as u32;
            }
            let l = label_of[root];
            self.runs[i].set = l;
            let r = self.runs[i];
            let c = &mut comps[l as usize - 1];
            c.bbox[0] = c.bbox[0].min(r.x0);
            c.bbox[1] = c.bbox[1].min(r.y);
            c.bbox[2] = c.bbox[2].max(r.x1);
            c.bbox[3] = c.bbox[3].max(r.y + 1);
            c.pixels += r.x1 - r.x0;
        }
        self.labels.clear();
        self.labels.resize(w * h, 0);
        for r in &self.runs {
            let base = r.y as usize * w;
            self.labels[base + r.x0 as usize..base + r.x1 as usize].fill(r.set);
        }
        comps
    }
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = (ra.min(rb), ra.max(rb));
        parent[hi as usize] = lo;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: &[&str]) -> (Vec<u8>, usize, usize) {
        let w = rows[0].len();
        let m = rows
            .iter()
            .flat_map(|r| r.bytes().map(|b| u8::from(b == b'#')))
            .collect();
        (m, w, rows.len())
    }

    #[test]
    fn eight_connected_parts_with_boxes() {
        let (m, w, h) = grid(&[
            "##....#", //
            ".#...#.", //
            "......#", //
            "###....", //
            "..#..##", //
        ]);
        let mut l = Labeller::default();
        let c = l.label(&m, w, h);
        assert_eq!(c.len(), 4, "{c:?}");
        assert_eq!(c[0].bbox, [0, 0, 2, 2]);
        assert_eq!(c[0].pixels, 3);
        // The diagonal chain on the right is one part.
        assert_eq!(c[1].bbox, [5, 0, 7, 3]);
        assert_eq!(c[1].pixels, 3);
        assert_eq!(c[2].bbox, [0, 3, 3, 5]);
        assert_eq!(c[3].bbox, [5, 4, 7, 5]);
        assert_eq!(l.labels[6], c[1].label);
        assert_eq!(l.labels[2 * w + 6], c[1].label);
        assert_eq!(l.labels[2], 0);
    }

    #[test]
    fn u_shape_joins_late() {
        let (m, w, h) = grid(&["#.#", "#.#", "###"]);
        let mut l = Labeller::default();
        let c = l.label(&m, w, h);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].pixels, 7);
        assert!(l
            .labels
            .iter()
            .enumerate()
            .all(|(i, &v)| (v == 1) == (m[i] == 1)));
    }
}
