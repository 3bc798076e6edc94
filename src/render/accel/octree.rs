//! The octree of the format's effects block: objects go by their bounding
//! boxes into an octree with at most "max objects per leaf" per leaf (and a
//! depth limit); an object overlapping several leaves is listed in each.
//! Unbounded objects are not in it (the world tests them separately).
//!
//! Traversal visits the children a ray enters in order of entry distance
//! and stops once the nearest hit found is nearer than the next child, so
//! closest-hit queries stay ordered; any-hit queries must skip objects they
//! already saw (an object can be in several leaves).

use super::bvh::{Aabb, BoxRay, Node};

/// Levels below the root at most.
pub const MAX_DEPTH: u32 = 8;

#[derive(Clone, Debug, PartialEq)]
struct OctNode {
    bounds: Aabb<f64>,
    /// Index of the first of eight consecutive children; 0 for a leaf.
    first_child: u32,
    /// A leaf's objects: `items[start..start + len]`.
    start: u32,
    len: u32,
}

/// An octree over object boxes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Octree {
    nodes: Vec<OctNode>,
    /// Leaf contents: input indices.
    items: Vec<u32>,
}

fn overlaps(a: &Aabb<f64>, b: &Aabb<f64>) -> bool {
    (0..3).all(|k| a.min[k] <= b.max[k] && b.min[k] <= a.max[k])
}

impl Octree {
    /// Builds over `boxes` with at most `max_per_leaf` objects per leaf
    /// (where the depth limit and overlaps allow).
    pub fn build(boxes: &[Aabb<f64>], max_per_leaf: usize) -> Octree {
        let mut tree = Octree::default();
        if boxes.is_empty() {
            return tree;
        }
        let mut root = Aabb::EMPTY;
        for b in boxes.iter().filter(|b| !b.is_empty()) {
            root.grow(b);
        }
        if root.is_empty() {
            root = Aabb { min: [0.0; 3], max: [0.0; 3] };
        }
        // A cube around everything, so the octants stay cubes.
        let size = (0..3).map(|k| root.max[k] - root.min[k]).fold(0.0, f64::max);
        let centre: [f64; 3] = std::array::from_fn(|k| 0.5 * (root.min[k] + root.max[k]));
        let half = 0.5 * size * (1.0 + 1e-9) + 1e-300;
        let cube = Aabb { min: centre.map(|c| c - half), max: centre.map(|c| c + half) };
        tree.nodes.push(OctNode { bounds: cube, first_child: 0, start: 0, len: 0 });
        let all: Vec<u32> = (0..boxes.len() as u32).filter(|&i| !boxes[i as usize].is_empty()).collect();
        tree.fill(0, all, boxes, max_per_leaf.max(1), 0);
        tree
    }

    fn fill(&mut self, node: usize, items: Vec<u32>, boxes: &[Aabb<f64>], max: usize, depth: u32) {
        let make_leaf = |tree: &mut Octree, items: Vec<u32>| {
            tree.nodes[node].start = tree.items.len() as u32;
            tree.nodes[node].len = items.len() as u32;
            tree.items.extend(items);
        };
        if items.len() <= max || depth >= MAX_DEPTH {
            return make_leaf(self, items);
        }
        let b = self.nodes[node].bounds;
        let mid: [f64; 3] = std::array::from_fn(|k| 0.5 * (b.min[k] + b.max[k]));
        let children: Vec<(Aabb<f64>, Vec<u32>)> = (0..8)
            .map(|c| {
                let pick =
                    |k: usize, bit: usize| if c & bit == 0 { (b.min[k], mid[k]) } else { (mid[k], b.max[k]) };
                let (x, y, z) = (pick(0, 1), pick(1, 2), pick(2, 4));
                let cb = Aabb { min: [x.0, y.0, z.0], max: [x.1, y.1, z.1] };
                let inside = items.iter().copied().filter(|&i| overlaps(&cb, &boxes[i as usize])).collect();
                (cb, inside)
            })
            .collect();
        // No progress (every object straddles every octant): stop here.
        if children.iter().all(|(_, inside)| inside.len() == items.len()) {
            return make_leaf(self, items);
        }
        let first = self.nodes.len();
        self.nodes[node].first_child = first as u32;
        for (cb, _) in &children {
            self.nodes.push(OctNode { bounds: *cb, first_child: 0, start: 0, len: 0 });
        }
        for (c, (_, inside)) in children.into_iter().enumerate() {
            self.fill(first + c, inside, boxes, max, depth + 1);
        }
    }

    /// Number of nodes (for statistics).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Visits the objects of the leaves the ray enters in `(t_min, t_max)`,
    /// nearer leaves first; `visit(object, &mut t_max)` may shrink `t_max`
    /// and returns `true` to stop.
    pub fn traverse(
        &self,
        ray: &BoxRay<f64>,
        t_min: f64,
        t_max: f64,
        mut visit: impl FnMut(u32, &mut f64) -> bool,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let mut t_max = t_max;
        if self.hit(0, ray, t_min, t_max).is_some() {
            self.visit_node(0, ray, t_min, &mut t_max, &mut visit);
        }
    }

    fn hit(&self, node: usize, ray: &BoxRay<f64>, t_min: f64, t_max: f64) -> Option<f64> {
        let b = &self.nodes[node].bounds;
        Node { bounds: [b.min, b.max], offset: 0, count: 1, axis: 0 }.hit(ray, t_min, t_max)
    }

    fn visit_node(
        &self,
        node: usize,
        ray: &BoxRay<f64>,
        t_min: f64,
        t_max: &mut f64,
        visit: &mut impl FnMut(u32, &mut f64) -> bool,
    ) -> bool {
        let n = &self.nodes[node];
        if n.first_child == 0 {
            let items = &self.items[n.start as usize..(n.start + n.len) as usize];
            return items.iter().any(|&i| visit(i, t_max));
        }
        let mut order = [(0.0f64, 0usize); 8];
        let mut count = 0;
        for c in 0..8 {
            let child = n.first_child as usize + c;
            if let Some(near) = self.hit(child, ray, t_min, *t_max) {
                // Insertion sort by entry distance.
                let mut k = count;
                while k > 0 && order[k - 1].0 > near {
                    order[k] = order[k - 1];
                    k -= 1;
                }
                order[k] = (near, child);
                count += 1;
            }
        }
        for &(near, child) in &order[..count] {
            if near > *t_max {
                break;
            }
            if self.visit_node(child, ray, t_min, t_max, visit) {
                return true;
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leaves_hold_at_most_max_and_rays_find_every_box() {
        let boxes: Vec<Aabb<f64>> = (0..500)
            .map(|i| {
                let c = [(i % 10) as f64, ((i / 10) % 10) as f64, (i / 100) as f64];
                Aabb { min: c.map(|x| x - 0.2), max: c.map(|x| x + 0.2) }
            })
            .collect();
        let tree = Octree::build(&boxes, 4);
        assert!(tree.len() > 8);
        // The boxes do not overlap, so no leaf above the depth limit holds
        // more than four.
        assert!(tree.nodes.iter().all(|n| n.first_child != 0 || n.len <= 4));
        let ray = BoxRay::new([-1.0, 3.05, 2.05], [1.0, 0.0, 0.0]);
        let mut seen = Vec::new();
        tree.traverse(&ray, 0.0, f64::INFINITY, |i, _| {
            seen.push(i);
            false
        });
        seen.sort();
        seen.dedup();
        // Every box the ray crosses (those at y = 3, z = 2) is visited, and
        // the traversal stays near the ray (a small fraction of all boxes).
        let crossed: Vec<u32> = (0..10).map(|x| 200 + 30 + x).collect();
        assert!(crossed.iter().all(|c| seen.contains(c)), "{seen:?}");
        assert!(seen.len() < 40, "{} boxes visited", seen.len());
    }
}
