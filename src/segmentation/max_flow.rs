//! The minimum s-t cut of a graph by Boykov and Kolmogorov's augmenting
//! paths ("An experimental comparison of min-cut/max-flow algorithms for
//! energy minimization in vision", PAMI 2004): two search trees, one from
//! the source and one from the sink, grown until they touch, the path
//! between them augmented, the trees repaired by adopting orphans, and
//! grown again. It suits image grids, where the trees are reused.
//!
//! Capacities are costs (any unit, non-negative). A node ends on the
//! source side when the cut keeps it joined to the source: in GrabCut the
//! source is the person, the sink the background, a node's sink capacity
//! the cost of calling it person and its source capacity the cost of
//! calling it background.

use std::collections::VecDeque;

const NONE: u32 = u32::MAX;
const TERMINAL: u32 = u32::MAX - 1;
const ORPHAN: u32 = u32::MAX - 2;
const INFINITE_DISTANCE: u32 = u32::MAX;

/// A graph being built: nodes `0..n`, edges added in pairs of arcs.
pub struct FlowGraph {
    /// Per node, its net terminal capacity: source minus sink.
    terminal: Vec<f64>,
    /// Per edge: (from, to, capacity from -> to, capacity to -> from).
    edges: Vec<(u32, u32, f64, f64)>,
    /// The capacity every node has to both terminals (it cancels in the
    /// cut's value but not in its cost).
    shared: f64,
}

impl FlowGraph {
    pub fn new(nodes: usize) -> Self {
        Self {
            terminal: vec![0.0; nodes],
            edges: Vec::new(),
            shared: 0.0,
        }
    }

    /// Adds `to_source` and `to_sink` to node `node`'s terminal capacities
    /// (each at least 0).
    pub fn add_terminal(&mut self, node: usize, to_source: f64, to_sink: f64) {
        let (s, t) = (to_source.max(0.0), to_sink.max(0.0));
        self.terminal[node] += s - t;
        self.shared += s.min(t);
    }

    /// Adds an edge between `a` and `b` with capacity `ab` from `a` to `b`
    /// and `ba` back (each at least 0).
    pub fn add_edge(&mut self, a: usize, b: usize, ab: f64, ba: f64) {
        if a != b {
            self.edges
                .push((a as u32, b as u32, ab.max(0.0), ba.max(0.0)));
        }
    }

    /// The minimum cut: its cost and, per node, whether it lies on the
    /// source side.
    pub fn min_cut(self) -> MinCut {
        Solver::new(self).run()
    }
}

/// The outcome of [`FlowGraph::min_cut`].
#[derive(Clone, Debug, PartialEq)]
pub struct MinCut {
    /// The cut's cost (the maximum flow), terminal capacities shared by
    /// both terminals included.
    pub cost: f64,
    /// Per node: on the source side.
    pub source_side: Vec<bool>,
}

struct Solver {
    /// CSR: the arcs leaving node i are `first[i]..first[i + 1]`.
    first: Vec<u32>,
    head: Vec<u32>,
    sister: Vec<u32>,
    capacity: Vec<f64>,
    terminal: Vec<f64>,
    /// The arc from a node to its parent in its tree, or NONE, TERMINAL,
    /// ORPHAN.
    parent: Vec<u32>,
    in_sink_tree: Vec<bool>,
    timestamp: Vec<u32>,
    distance: Vec<u32>,
    active: VecDeque<u32>,
    is_active: Vec<bool>,
    orphans: VecDeque<u32>,
    time: u32,
    flow: f64,
}

impl Solver {
    fn new(graph: FlowGraph) -> Self {
        let n = graph.terminal.len();
        let mut degree = vec![0u32; n + 1];
        for &(a, b, _, _) in &graph.edges {
            degree[a as usize + 1] += 1;
            degree[b as usize + 1] += 1;
        }
        for i in 0..n {
            degree[i + 1] += degree[i];
        }
        let first = degree.clone();
        let arcs = 2 * graph.edges.len();
        let (mut head, mut sister, mut capacity) =
            (vec![0u32; arcs], vec![0u32; arcs], vec![0.0; arcs]);
        let mut next = degree;
        for &(a, b, ab, ba) in &graph.edges {
            let (i, j) = (next[a as usize], next[b as usize]);
            next[a as usize] += 1;
            next[b as usize] += 1;
            head[i as usize] = b;
            capacity[i as usize] = ab;
            sister[i as usize] = j;
            head[j as usize] = a;
            capacity[j as usize] = ba;
            sister[j as usize] = i;
        }
        Self {
            first,
            head,
            sister,
            capacity,
            terminal: graph.terminal,
            parent: vec![NONE; n],
            in_sink_tree: vec![false; n],
            timestamp: vec![0; n],
            distance: vec![0; n],
            active: VecDeque::new(),
            is_active: vec![false; n],
            orphans: VecDeque::new(),
            time: 0,
            flow: graph.shared,
        }
    }

    fn arcs(&self, i: u32) -> std::ops::Range<usize> {
        self.first[i as usize] as usize..self.first[i as usize + 1] as usize
    }

    fn activate(&mut self, i: u32) {
        if !self.is_active[i as usize] {
            self.is_active[i as usize] = true;
            self.active.push_back(i);
        }
    }

    fn next_active(&mut self) -> Option<u32> {
        while let Some(i) = self.active.pop_front() {
            self.is_active[i as usize] = false;
            if self.parent[i as usize] != NONE {
                return Some(i);
            }
        }
        None
    }

    fn run(mut self) -> MinCut {
        let n = self.terminal.len() as u32;
        for i in 0..n {
            let t = self.terminal[i as usize];
            if t != 0.0 {
                self.in_sink_tree[i as usize] = t < 0.0;
                self.parent[i as usize] = TERMINAL;
                self.distance[i as usize] = 1;
                self.activate(i);
            }
        }
        while let Some(i) = self.next_active() {
            if let Some(bridge) = self.grow(i) {
                // The node may still have paths to grow: keep it first.
                self.is_active[i as usize] = true;
                self.active.push_front(i);
                self.time += 1;
                self.augment(bridge);
                self.adopt_orphans();
            }
        }
        let source_side = (0..n as usize)
            .map(|i| self.parent[i] != NONE && !self.in_sink_tree[i])
            .collect();
        MinCut {
            cost: self.flow,
            source_side,
        }
    }

    /// Grows node `i`'s tree by one layer; the arc (source tree to sink
    /// tree) where it met the other tree, if it did.
    fn grow(&mut self, i: u32) -> Option<u32> {
        let sink = self.in_sink_tree[i as usize];
        for a in self.arcs(i) {
            // The arc flow would take: i -> j in the source tree, j -> i in
            // the sink tree.
            let along = if sink { self.sister[a] as usize } else { a };
            if self.capacity[along] <= 0.0 {
                continue;
            }
            let j = self.head[a];
            let ju = j as usize;
            if self.parent[ju] == NONE {
                self.in_sink_tree[ju] = sink;
                self.parent[ju] = self.sister[a];
                self.timestamp[ju] = self.timestamp[i as usize];
                self.distance[ju] = self.distance[i as usize] + 1;
                self.activate(j);
            } else if self.in_sink_tree[ju] != sink {
                return Some(along as u32);
            } else if self.timestamp[ju] <= self.timestamp[i as usize]
                && self.distance[ju] > self.distance[i as usize]
            {
                // A shorter way to the terminal for j.
                self.parent[ju] = self.sister[a];
                self.timestamp[ju] = self.timestamp[i as usize];
                self.distance[ju] = self.distance[i as usize] + 1;
            }
        }
        None
    }

    fn tail(&self, arc: u32) -> u32 {
        self.head[self.sister[arc as usize] as usize]
    }

    fn make_orphan(&mut self, i: u32) {
        self.parent[i as usize] = ORPHAN;
        self.orphans.push_front(i);
    }

    /// Pushes the bottleneck along source -> ... -> bridge -> ... -> sink.
    fn augment(&mut self, bridge: u32) {
        let mut bottleneck = self.capacity[bridge as usize];
        let mut i = self.tail(bridge);
        loop {
            let a = self.parent[i as usize];
            if a == TERMINAL {
                break;
            }
            bottleneck = bottleneck.min(self.capacity[self.sister[a as usize] as usize]);
            i = self.head[a as usize];
        }
        bottleneck = bottleneck.min(self.terminal[i as usize]);
        let mut i = self.head[bridge as usize];
        loop {
            let a = self.parent[i as usize];
            if a == TERMINAL {
                break;
            }
            bottleneck = bottleneck.min(self.capacity[a as usize]);
            i = self.head[a as usize];
        }
        bottleneck = bottleneck.min(-self.terminal[i as usize]);

        self.capacity[self.sister[bridge as usize] as usize] += bottleneck;
        self.capacity[bridge as usize] -= bottleneck;
        let mut i = self.tail(bridge);
        loop {
            let a = self.parent[i as usize];
            if a == TERMINAL {
                break;
            }
            let down = self.sister[a as usize] as usize;
            self.capacity[a as usize] += bottleneck;
            self.capacity[down] -= bottleneck;
            if self.capacity[down] <= 0.0 {
                self.make_orphan(i);
            }
            i = self.head[a as usize];
        }
        self.terminal[i as usize] -= bottleneck;
        if self.terminal[i as usize] <= 0.0 {
            self.make_orphan(i);
        }
        let mut i = self.head[bridge as usize];
        loop {
            let a = self.parent[i as usize];
            if a == TERMINAL {
                break;
            }
            let up = self.sister[a as usize] as usize;
            self.capacity[up] += bottleneck;
            self.capacity[a as usize] -= bottleneck;
            if self.capacity[a as usize] <= 0.0 {
                self.make_orphan(i);
            }
            i = self.head[a as usize];
        }
        self.terminal[i as usize] += bottleneck;
        if self.terminal[i as usize] >= 0.0 {
            self.make_orphan(i);
        }
        self.flow += bottleneck;
    }

    /// The distance from `j` to its tree's terminal, through valid
    /// parents; INFINITE_DISTANCE where its way ends at an orphan.
    fn distance_to_terminal(&mut self, j: u32) -> u32 {
        let mut d = 0u32;
        let mut k = j;
        loop {
            let ku = k as usize;
            if self.timestamp[ku] == self.time {
                d += self.distance[ku];
                break;
            }
            let a = self.parent[ku];
            d += 1;
            if a == TERMINAL {
                self.timestamp[ku] = self.time;
                self.distance[ku] = 1;
                break;
            }
            if a == ORPHAN || a == NONE {
                return INFINITE_DISTANCE;
            }
            k = self.head[a as usize];
        }
        // Mark the way, so later searches stop early.
        let mut k = j;
        let mut dk = d;
        while self.timestamp[k as usize] != self.time {
            self.timestamp[k as usize] = self.time;
            self.distance[k as usize] = dk;
            dk -= 1;
            k = self.head[self.parent[k as usize] as usize];
        }
        d
    }

    fn adopt_orphans(&mut self) {
        while let Some(i) = self.orphans.pop_front() {
            let sink = self.in_sink_tree[i as usize];
            let mut best: Option<(u32, u32)> = None;
            for a in self.arcs(i) {
                // A parent j must be able to send flow i's way.
                let towards_i = if sink { a } else { self.sister[a] as usize };
                if self.capacity[towards_i] <= 0.0 {
                    continue;
                }
                let j = self.head[a];
                if self.in_sink_tree[j as usize] != sink || self.parent[j as usize] == NONE {
                    continue;
                }
                let d = self.distance_to_terminal(j);
                if d != INFINITE_DISTANCE && best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((a as u32, d));
                }
            }
            if let Some((a, d)) = best {
                self.parent[i as usize] = a;
                self.timestamp[i as usize] = self.time;
                self.distance[i as usize] = d + 1;
                continue;
            }
            // No parent: i leaves its tree; its children become orphans and
            // its neighbours that could reach it try again.
            for a in self.arcs(i) {
                let j = self.head[a];
                let ju = j as usize;
                if self.in_sink_tree[ju] != sink || self.parent[ju] == NONE {
                    continue;
                }
                let towards_i = if sink { a } else { self.sister[a] as usize };
                if self.capacity[towards_i] > 0.0 {
                    self.activate(j);
                }
                let p = self.parent[ju];
                if p != TERMINAL && p != ORPHAN && self.head[p as usize] == i {
                    self.parent[ju] = ORPHAN;
                    self.orphans.push_back(j);
                }
            }
            self.parent[i as usize] = NONE;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cut of every labelling, by brute force.
    fn brute_force(n: usize, terminals: &[(f64, f64)], edges: &[(usize, usize, f64, f64)]) -> f64 {
        (0..1u32 << n)
            .map(|mask| {
                let source = |i: usize| mask & (1 << i) != 0;
                let mut cost = 0.0;
                for (i, &(s, t)) in terminals.iter().enumerate() {
                    cost += if source(i) { t } else { s };
                }
                for &(a, b, ab, ba) in edges {
                    if source(a) && !source(b) {
                        cost += ab;
                    }
                    if source(b) && !source(a) {
                        cost += ba;
                    }
                }
                cost
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn the_cut_is_the_cheapest_labelling_on_random_graphs() {
        let mut seed = 12345u64;
        let mut random = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) % 1000) as f64 / 100.0
        };
        for n in [2usize, 5, 8, 11] {
            for _ in 0..20 {
                let terminals: Vec<(f64, f64)> = (0..n).map(|_| (random(), random())).collect();
                let mut edges = Vec::new();
                for a in 0..n {
                    for b in a + 1..n {
                        if random() < 4.0 {
                            edges.push((a, b, random(), random()));
                        }
                    }
                }
                let mut graph = FlowGraph::new(n);
                for (i, &(s, t)) in terminals.iter().enumerate() {
                    graph.add_terminal(i, s, t);
                }
                for &(a, b, ab, ba) in &edges {
                    graph.add_edge(a, b, ab, ba);
                }
                let cut = graph.min_cut();
                let best = brute_force(n, &terminals, &edges);
                assert!(
                    (cut.cost - best).abs() < 1e-9,
                    "flow {} against {best}",
                    cut.cost
                );
                // The labelling costs what the flow says.
                let source = |i: usize| cut.source_side[i];
                let mut cost = 0.0;
                for (i, &(s, t)) in terminals.iter().enumerate() {
                    cost += if source(i) { t } else { s };
                }
                for &(a, b, ab, ba) in &edges {
                    if source(a) && !source(b) {
                        cost += ab;
                    }
                    if source(b) && !source(a) {
                        cost += ba;
                    }
                }
                assert!(
                    (cost - best).abs() < 1e-9,
                    "labelling {cost} against {best}"
                );
            }
        }
    }
}
