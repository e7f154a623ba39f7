//! Collision meshes as convex hulls: a `<mesh filename scale>` resolved
//! (`package://NAME/...`, `file://`, absolute, or relative to the URDF's
//! folder), read (STL binary or ASCII by stl_io, OBJ by tobj), its convex
//! hull taken (parry3d's quickhull), scaled, and its vertices reduced to
//! [`LoadOptions::max_hull_points`] by farthest-point sampling.
//!
//! Why hulls: against flat ground only the lowest points of a shape touch,
//! and those are always vertices of its convex hull, so the hull loses
//! nothing a non-convex mesh would give. Why a cap: the articulated engine
//! transforms every candidate point of a shape near the ground each step,
//! and a CAD mesh's hull has hundreds of vertices.

use std::collections::HashMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use super::LoadOptions;
use super::model::Geometry;
use crate::SimError;

/// Meshes of one load, each file read and its hull taken once.
pub(super) struct Meshes<'a> {
    /// The URDF's folder, where relative paths start.
    dir: Option<&'a Path>,
    options: &'a LoadOptions,
    /// Per resolved file: its hull's vertices, unscaled.
    hulls: HashMap<PathBuf, Rc<Vec<[f64; 3]>>>,
}

impl<'a> Meshes<'a> {
    pub fn new(dir: Option<&'a Path>, options: &'a LoadOptions) -> Self {
        Meshes {
            dir,
            options,
            hulls: HashMap::new(),
        }
    }

    /// A `<mesh>` as its convex hull's points, scaled and reduced; a
    /// reduction is reported in `warnings`.
    pub fn hull(
        &mut self,
        element: &str,
        filename: &str,
        scale: Option<&urdf_rs::Vec3>,
        warnings: &mut Vec<String>,
    ) -> Result<Geometry, SimError> {
        let scale = scale.map_or([1.0; 3], |s| s.0);
        if !scale.iter().all(|s| s.is_finite() && *s != 0.0) {
            return Err(SimError::urdf(
                element,
                format!("mesh `{filename}`: scale must be finite and non-zero, found {scale:?}"),
            ));
        }
        let file = self.resolve(element, filename)?;
        let hull = match self.hulls.get(&file) {
            Some(hull) => Rc::clone(hull),
            None => {
                let hull = Rc::new(read_hull(element, &file)?);
                self.hulls.insert(file.clone(), Rc::clone(&hull));
                hull
            }
        };
        let points: Vec<[f64; 3]> = (hull.iter())
            .map(|p| [p[0] * scale[0], p[1] * scale[1], p[2] * scale[2]])
            .collect();
        let cap = self.options.max_hull_points;
        let kept = farthest_points(&points, cap);
        if kept.len() < points.len() {
            warnings.push(format!(
                "{element}: mesh `{}`: its convex hull has {} vertices, reduced to {} contact \
                 points by farthest-point sampling (the cap `max_hull_points`)",
                file.display(),
                points.len(),
                kept.len()
            ));
            check_solid(element, &file, &kept)?;
        }
        Ok(Geometry::Mesh { file, points: kept })
    }

    /// The file a mesh's `filename` names, which must exist.
    pub(super) fn resolve(&self, element: &str, filename: &str) -> Result<PathBuf, SimError> {
        let path = if let Some(rest) = filename.strip_prefix("package://") {
            let (package, rest) = rest.split_once('/').unwrap_or((rest, ""));
            self.package_dir(element, filename, package)?.join(rest)
        } else if let Some(rest) = filename.strip_prefix("file://") {
            PathBuf::from(rest)
        } else if filename.contains("://") {
            return Err(SimError::urdf(
                element,
                format!("mesh `{filename}`: only `package://`, `file://` and plain paths are read"),
            ));
        } else if Path::new(filename).is_absolute() {
            PathBuf::from(filename)
        } else {
            let Some(dir) = self.dir else {
                return Err(SimError::urdf(
                    element,
                    format!(
                        "mesh `{filename}`: a relative path needs the URDF's folder \
                         (load the URDF from its file)"
                    ),
                ));
            };
            dir.join(filename)
        };
        if !path.is_file() {
            return Err(SimError::urdf(
                element,
                format!("mesh `{filename}`: no such file `{}`", path.display()),
            ));
        }
        Ok(path)
    }

    /// The folder of `package`: the one the options give, else the first
    /// of the URDF's ancestor folders named so or holding a folder so named.
    fn package_dir(
        &self,
        element: &str,
        filename: &str,
        package: &str,
    ) -> Result<PathBuf, SimError> {
        if let Some(dir) = self.options.package_dirs.get(package) {
            return Ok(dir.clone());
        }
        let start = self.dir.and_then(|d| std::path::absolute(d).ok());
        for dir in start.iter().flat_map(|d| d.ancestors()) {
            if dir.file_name().is_some_and(|n| n == package) {
                return Ok(dir.to_path_buf());
            }
            let inside = dir.join(package);
            if inside.is_dir() {
                return Ok(inside);
            }
        }
        let searched = match &start {
            Some(dir) => format!(
                "none of the ancestors of `{}` is or holds it",
                dir.display()
            ),
            None => "the URDF came from no file to search from".to_string(),
        };
        Err(SimError::urdf(
            element,
            format!(
                "mesh `{filename}`: package `{package}` is not found: no folder is given for \
                 it (`package_dirs`) and {searched}"
            ),
        ))
    }
}

/// Reads a mesh file's vertices and returns its convex hull's.
/// The largest mesh file read (a CAD collision mesh is a few MB).
const MAX_MESH_BYTES: u64 = 256 << 20;

fn read_hull(element: &str, file: &Path) -> Result<Vec<[f64; 3]>, SimError> {
    let fail =
        |message: String| SimError::urdf(element, format!("mesh `{}`: {message}", file.display()));
    let extension = (file.extension().and_then(|e| e.to_str()))
        .unwrap_or("")
        .to_ascii_lowercase();
    super::bounded_file(file, MAX_MESH_BYTES).map_err(fail)?;
    let vertices = match extension.as_str() {
        "stl" => read_stl(file).map_err(|e| fail(format!("not a readable STL file: {e}")))?,
        "obj" => read_obj(file).map_err(|e| fail(format!("not a readable OBJ file: {e}")))?,
        other => {
            return Err(fail(format!(
                "the format `.{other}` is not read for collisions (STL or OBJ are)"
            )));
        }
    };
    if vertices.is_empty() {
        return Err(fail("has no vertices".into()));
    }
    if !vertices.iter().flatten().all(|v| v.is_finite()) {
        return Err(fail("has a non-finite vertex coordinate".into()));
    }
    let as_f64: Vec<[f64; 3]> = vertices.iter().map(|v| v.map(f64::from)).collect();
    check_solid(element, file, &as_f64)?;
    let points: Vec<parry3d::math::Vector3> = (vertices.iter())
        .map(|v| parry3d::math::Vector3::new(v[0], v[1], v[2]))
        .collect();
    let (hull, _) = parry3d::transformation::try_convex_hull(&points)
        .map_err(|e| fail(format!("its convex hull cannot be computed ({e:?})")))?;
    // The hull's vertices are some of the file's points, exactly.
    Ok(hull
        .iter()
        .map(|p| [p.x, p.y, p.z].map(f64::from))
        .collect())
}

fn read_stl(file: &Path) -> Result<Vec<[f32; 3]>, String> {
    let mut bytes = std::fs::read(file).map_err(|e| e.to_string())?;
    // A binary STL's 80-byte header is free text, and some exporters begin
    // it with `solid` like an ASCII file: stl_io would read it as ASCII.
    // A file of exactly the binary size is binary whatever its header says.
    if bytes.len() >= 84 && bytes.starts_with(b"solid") {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        if bytes.len() == 84 + 50 * count {
            bytes[..5].fill(b' ');
        }
    }
    let mesh = stl_io::read_stl(&mut Cursor::new(bytes)).map_err(|e| e.to_string())?;
    Ok(mesh.vertices.iter().map(|v| v.0).collect())
}

fn read_obj(file: &Path) -> Result<Vec<[f32; 3]>, String> {
    let text = std::fs::read(file).map_err(|e| e.to_string())?;
    let options = tobj::LoadOptions {
        single_index: false,
        triangulate: false,
        ignore_points: false,
        ignore_lines: false,
    };
    // Materials are never read: only the geometry matters here.
    let (models, _) =
        tobj::load_obj_buf(&mut Cursor::new(text), &options, |_| Ok(Default::default()))
            .map_err(|e| e.to_string())?;
    let positions = models.iter().flat_map(|m| m.mesh.positions.chunks_exact(3));
    Ok(positions.map(|p| [p[0], p[1], p[2]]).collect())
}

/// An error unless `points` span a solid: four of them not in one plane,
/// to a millionth of their extent (the f32 files' own precision).
fn check_solid(element: &str, file: &Path, points: &[[f64; 3]]) -> Result<(), SimError> {
    let v = |p: &[f64; 3]| nalgebra::Vector3::new(p[0], p[1], p[2]);
    let farthest = |measure: &dyn Fn(&nalgebra::Vector3<f64>) -> f64| {
        (points.iter().map(v)).map(|p| (measure(&p), p)).fold(
            (-1.0, nalgebra::Vector3::zeros()),
            |a, b| {
                if b.0 > a.0 { b } else { a }
            },
        )
    };
    let p0 = v(&points[0]);
    let (d1, p1) = farthest(&|p| (p - p0).norm());
    let tolerance = 1e-6 * d1;
    let line = (p1 - p0).normalize();
    let (d2, p2) = farthest(&|p| (p - p0).cross(&line).norm());
    let normal = line.cross(&(p2 - p0)).normalize();
    let (d3, _) = farthest(&|p| (p - p0).dot(&normal).abs());
    let shape = if d1 <= 0.0 || d2 <= tolerance {
        Some("in one point or along one line")
    } else if d3 <= tolerance {
        Some("all in one plane")
    } else {
        None
    };
    match shape {
        None => Ok(()),
        Some(shape) => Err(SimError::urdf(
            element,
            format!(
                "mesh `{}`: its {} points are {shape}, so its convex hull is degenerate \
                 (a collision mesh needs 4 points not in one plane)",
                file.display(),
                points.len()
            ),
        )),
    }
}

/// At most `cap` of `points`: the extreme points along each axis first,
/// then by farthest-point sampling (each next point the one farthest from
/// those chosen, the first on a tie), in their original order. The same
/// points always give the same choice.
pub(super) fn farthest_points(points: &[[f64; 3]], cap: usize) -> Vec<[f64; 3]> {
    if points.len() <= cap {
        return points.to_vec();
    }
    let mut chosen: Vec<usize> = Vec::with_capacity(cap);
    for axis in 0..3 {
        let key = |&i: &usize| points[i][axis];
        let all = 0..points.len();
        let lowest = all.clone().min_by(|a, b| key(a).total_cmp(&key(b)));
        // `max_by` keeps the last of equals: reverse to keep the first.
        let highest = all.rev().max_by(|a, b| key(a).total_cmp(&key(b)));
        for i in [lowest, highest].into_iter().flatten() {
            if !chosen.contains(&i) && chosen.len() < cap {
                chosen.push(i);
            }
        }
    }
    let distance = |a: &[f64; 3], b: &[f64; 3]| {
        let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    };
    let mut nearest = vec![f64::INFINITY; points.len()];
    let update = |nearest: &mut [f64], c: usize| {
        for (n, p) in nearest.iter_mut().zip(points) {
            *n = n.min(distance(p, &points[c]));
        }
    };
    for &c in &chosen {
        update(&mut nearest, c);
    }
    while chosen.len() < cap {
        let (far, gap) =
            (nearest.iter().enumerate()).fold(
                (0, -1.0),
                |best, (i, &d)| if d > best.1 { (i, d) } else { best },
            );
        if gap <= 0.0 {
            break;
        }
        chosen.push(far);
        update(&mut nearest, far);
    }
    chosen.sort_unstable();
    chosen.iter().map(|&i| points[i]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn farthest_points_keep_the_extremes_and_spread_out() {
        // A dense ring with the poles of a sphere: the poles are extremes.
        let mut points: Vec<[f64; 3]> = (0..100)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 100.0;
                [a.cos(), a.sin(), 0.0]
            })
            .collect();
        points.push([0.0, 0.0, 2.0]);
        points.push([0.0, 0.0, -2.0]);
        let kept = farthest_points(&points, 10);
        assert_eq!(kept.len(), 10);
        assert!(kept.contains(&[0.0, 0.0, 2.0]) && kept.contains(&[0.0, 0.0, -2.0]));
        assert!(kept.contains(&[1.0, 0.0, 0.0]));
        // No two kept ring points are neighbours on the ring.
        let ring: Vec<&[f64; 3]> = kept.iter().filter(|p| p[2] == 0.0).collect();
        for (i, a) in ring.iter().enumerate() {
            for b in &ring[i + 1..] {
                let gap = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                assert!(gap > 0.3, "{a:?} and {b:?} are {gap} apart");
            }
        }
        assert_eq!(farthest_points(&points, 10), kept, "deterministic");
        assert_eq!(farthest_points(&points[..5], 10).len(), 5);
    }
}
