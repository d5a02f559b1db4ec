//! Checks that the imported surface is one connected, consistently oriented
//! 2-manifold with boundary.

use std::collections::HashMap;

/// Why a triangle mesh is not a connected, oriented manifold surface.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum TopologyError {
    #[error("edge {0}-{1} is shared by more than two triangles (non-manifold edge)")]
    NonManifoldEdge(u32, u32),
    #[error("triangles on edge {0}-{1} disagree in orientation (flipped faces)")]
    InconsistentOrientation(u32, u32),
    #[error("vertex {0} joins two separate fans of triangles (non-manifold vertex)")]
    NonManifoldVertex(u32),
    #[error("vertex {0} is used by no triangle")]
    UnusedVertex(u32),
    #[error("triangle {0} repeats a vertex (degenerate)")]
    DegenerateTriangle(usize),
    #[error("the surface falls apart into {0} separate pieces")]
    Disconnected(usize),
    #[error("the surface has no boundary (a closed surface was not expected)")]
    NoBoundary,
}

/// Verifies the mesh with `vertex_count` vertices and `triangles`.
pub fn check_manifold_with_boundary(
    vertex_count: usize,
    triangles: &[[u32; 3]],
) -> Result<(), TopologyError> {
    // Directed edges: each must appear once; the undirected edge at most twice.
    let mut directed: HashMap<(u32, u32), usize> = HashMap::with_capacity(triangles.len() * 3);
    for (ti, t) in triangles.iter().enumerate() {
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            return Err(TopologyError::DegenerateTriangle(ti));
        }
        for k in 0..3 {
            let e = (t[k], t[(k + 1) % 3]);
            if directed.insert(e, ti).is_some() {
                // Same directed edge twice: either flipped neighbour or >2 faces.
                let (a, b) = (e.0.min(e.1), e.0.max(e.1));
                let reverse_present = directed.contains_key(&(e.1, e.0));
                return Err(if reverse_present {
                    TopologyError::NonManifoldEdge(a, b)
                } else {
                    TopologyError::InconsistentOrientation(a, b)
                });
            }
        }
    }
    let mut used = vec![false; vertex_count];
    for t in triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    if let Some(v) = used.iter().position(|u| !u) {
        return Err(TopologyError::UnusedVertex(v as u32));
    }
    // Vertex fans: at each vertex, the incident triangles linked through the
    // edges at that vertex must form one fan.
    let mut incident: Vec<Vec<usize>> = vec![Vec::new(); vertex_count];
    for (ti, t) in triangles.iter().enumerate() {
        for &v in t {
            incident[v as usize].push(ti);
        }
    }
    let mut has_boundary = false;
    for (v, tris) in incident.iter().enumerate() {
        let v = v as u32;
        // Map each triangle at v to the next one around v (through edge v->next).
        let mut boundary_out = 0;
        for &ti in tris {
            let t = triangles[ti];
            let k = t.iter().position(|&x| x == v).expect("incident");
            let next = t[(k + 1) % 3];
            if !directed.contains_key(&(next, v)) {
                boundary_out += 1;
            }
        }
        if boundary_out > 0 {
            has_boundary = true;
        }
        if boundary_out > 1 {
            return Err(TopologyError::NonManifoldVertex(v));
        }
        // Walk the fan from one triangle and see that it reaches all of them.
        let start = if boundary_out == 1 {
            // Start at the triangle whose "previous" edge is a boundary edge.
            *tris
                .iter()
                .find(|&&ti| {
                    let t = triangles[ti];
                    let k = t.iter().position(|&x| x == v).expect("incident");
                    let prev = t[(k + 2) % 3];
                    !directed.contains_key(&(v, prev))
                })
                .unwrap_or(&tris[0])
        } else {
            tris[0]
        };
        let mut seen = 1;
        let mut cur = start;
        loop {
            let t = triangles[cur];
            let k = t.iter().position(|&x| x == v).expect("incident");
            let next = t[(k + 1) % 3];
            match directed.get(&(next, v)) {
                Some(&n) if n != start => {
                    cur = n;
                    seen += 1;
                    if seen > tris.len() {
                        return Err(TopologyError::NonManifoldVertex(v));
                    }
                }
                _ => break,
            }
        }
        if seen != tris.len() {
            return Err(TopologyError::NonManifoldVertex(v));
        }
    }
    if !has_boundary {
        return Err(TopologyError::NoBoundary);
    }
    // Connectivity over vertices (union-find through triangles).
    let mut parent: Vec<u32> = (0..vertex_count as u32).collect();
    fn find(p: &mut [u32], mut x: u32) -> u32 {
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x
    }
    for t in triangles {
        let a = find(&mut parent, t[0]);
        for &v in &t[1..] {
            let b = find(&mut parent, v);
            if a != b {
                parent[b as usize] = a;
            }
        }
    }
    let mut roots: Vec<u32> = (0..vertex_count as u32)
        .map(|v| find(&mut parent, v))
        .collect();
    roots.sort_unstable();
    roots.dedup();
    if roots.len() != 1 {
        return Err(TopologyError::Disconnected(roots.len()));
    }
    Ok(())
}
