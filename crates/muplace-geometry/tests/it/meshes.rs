//! Meshes: loading STL (binary, ASCII) and OBJ, closedness checks, and the inside test.

use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;

use muplace_geometry::{GeometryError, Point, load_mesh};

/// A UV sphere of radius `r` with outward triangles: `(vertices, triangles)`.
fn uv_sphere(r: f64, rings: usize, segments: usize) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let mut v = vec![[0.0, r, 0.0]];
    for i in 1..rings {
        let phi = PI * i as f64 / rings as f64;
        for j in 0..segments {
            let theta = 2.0 * PI * j as f64 / segments as f64;
            v.push([r * phi.sin() * theta.cos(), r * phi.cos(), r * phi.sin() * theta.sin()]);
        }
    }
    v.push([0.0, -r, 0.0]);
    let bottom = v.len() - 1;
    let at = |i: usize, j: usize| 1 + (i - 1) * segments + j % segments;
    let mut t = Vec::new();
    for j in 0..segments {
        t.push([0, at(1, j + 1), at(1, j)]);
        t.push([bottom, at(rings - 1, j), at(rings - 1, j + 1)]);
    }
    for i in 1..rings - 1 {
        for j in 0..segments {
            t.push([at(i, j), at(i, j + 1), at(i + 1, j)]);
            t.push([at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)]);
        }
    }
    (v, t)
}

fn write_ascii_stl(path: &Path, v: &[[f64; 3]], t: &[[usize; 3]]) {
    let mut s = String::from("solid test\n");
    for tri in t {
        let _ = writeln!(s, "facet normal 0 0 0\nouter loop");
        for &i in tri {
            let _ = writeln!(s, "vertex {} {} {}", v[i][0], v[i][1], v[i][2]);
        }
        let _ = writeln!(s, "endloop\nendfacet");
    }
    s.push_str("endsolid test\n");
    std::fs::write(path, s).unwrap_or_else(|e| unreachable!("{e}"));
}

fn write_binary_stl(path: &Path, v: &[[f64; 3]], t: &[[usize; 3]]) {
    let mut bytes = vec![0u8; 80];
    bytes.extend((t.len() as u32).to_le_bytes());
    for tri in t {
        bytes.extend([0f32; 3].iter().flat_map(|c| c.to_le_bytes()));
        for &i in tri {
            bytes.extend(v[i].iter().flat_map(|&c| (c as f32).to_le_bytes()));
        }
        bytes.extend([0u8; 2]);
    }
    std::fs::write(path, bytes).unwrap_or_else(|e| unreachable!("{e}"));
}

fn write_obj(path: &Path, v: &[[f64; 3]], t: &[[usize; 3]]) {
    let mut s = String::new();
    for p in v {
        let _ = writeln!(s, "v {} {} {}", p[0], p[1], p[2]);
    }
    for tri in t {
        let _ = writeln!(s, "f {} {} {}", tri[0] + 1, tri[1] + 1, tri[2] + 1);
    }
    std::fs::write(path, s).unwrap_or_else(|e| unreachable!("{e}"));
}

#[test]
fn closed_meshes_in_every_format_are_solids() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
    let (v, t) = uv_sphere(10.0, 24, 48);
    let files = [
        (dir.path().join("ball.stl"), write_ascii_stl as fn(&Path, &[[f64; 3]], &[[usize; 3]])),
        (dir.path().join("ball_binary.STL"), write_binary_stl),
        (dir.path().join("ball.obj"), write_obj),
    ];
    for (path, write) in &files {
        write(path, &v, &t);
        let solid = load_mesh(path, 2.0).unwrap_or_else(|e| unreachable!("{e}"));
        // The inscribed polyhedron of a radius-20 ball: volume a little below 4/3 π r³.
        let ball = 4.0 / 3.0 * PI * 8000.0;
        assert!(solid.volume() < ball && solid.volume() > 0.98 * ball, "{}: {}", path.display(), solid.volume());
        assert!(solid.contains(&Point::new(0.0, 0.0, 0.0)));
        assert!(solid.contains(&Point::new(19.0, 0.5, 0.5)));
        assert!(!solid.contains(&Point::new(20.5, 0.0, 0.0)));
        assert!(!solid.contains(&Point::new(15.0, 15.0, 0.0)));
    }
}

#[test]
fn inside_out_meshes_are_turned_around() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
    let (v, mut t) = uv_sphere(10.0, 8, 16);
    for tri in &mut t {
        tri.swap(1, 2);
    }
    let path = dir.path().join("inverted.obj");
    write_obj(&path, &v, &t);
    let solid = load_mesh(&path, 1.0).unwrap_or_else(|e| unreachable!("{e}"));
    assert!(solid.contains(&Point::origin()));
    assert!(solid.volume() > 0.0);
}

#[test]
fn broken_meshes_are_refused_with_the_check_that_failed() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| unreachable!("{e}"));
    let (v, t) = uv_sphere(10.0, 8, 16);
    let open = dir.path().join("open.stl");
    write_ascii_stl(&open, &v, &t[1..]);
    let err = load_mesh(&open, 1.0).map(|_| ()).unwrap_err();
    assert!(matches!(err, GeometryError::MeshNotClosed { .. }), "{err}");
    assert!(err.to_string().contains("belongs to one triangle only"), "{err}");

    let mut flipped = t.clone();
    flipped[3].swap(1, 2);
    let path = dir.path().join("flipped.obj");
    write_obj(&path, &v, &flipped);
    let err = load_mesh(&path, 1.0).map(|_| ()).unwrap_err();
    assert!(err.to_string().contains("not consistently oriented"), "{err}");

    let missing = dir.path().join("missing.stl");
    assert!(matches!(load_mesh(&missing, 1.0), Err(GeometryError::MeshIo { .. })));
    let empty = dir.path().join("empty.stl");
    std::fs::write(&empty, b"").unwrap_or_else(|e| unreachable!("{e}"));
    assert!(load_mesh(&empty, 1.0).map(|_| ()).unwrap_err().to_string().contains("empty"));
    let garbage = dir.path().join("garbage.obj");
    std::fs::write(&garbage, b"f 1 2 3\nthis is not an obj\n").unwrap_or_else(|e| unreachable!("{e}"));
    assert!(load_mesh(&garbage, 1.0).is_err());
    let unknown = dir.path().join("ball.ply");
    std::fs::write(&unknown, b"ply").unwrap_or_else(|e| unreachable!("{e}"));
    assert!(load_mesh(&unknown, 1.0).map(|_| ()).unwrap_err().to_string().contains(".stl"));
    assert!(load_mesh(&open, -1.0).is_err());
}
