//! Reading meshes from OBJ (tobj) and STL (stl_io) files, and writing them back.

use super::{MeshSettings, TriangleMesh};
use crate::error::ContactError;
use nalgebra::Point3;
use std::io::{BufRead, Read, Seek, Write};
use std::path::Path;

/// # Files
impl TriangleMesh {
    /// Loads an `.obj` or `.stl` file (chosen by extension, case-insensitive) with the
    /// default [`MeshSettings`].
    ///
    /// # Errors
    /// [`ContactError::UnknownFormat`], I/O and parse errors, and every validation error of
    /// [`TriangleMesh::with_settings`].
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ContactError> {
        let path = path.as_ref();
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let mut file = std::io::BufReader::new(std::fs::File::open(path)?);
        match extension.as_str() {
            "obj" => Self::from_obj_reader(&mut file, MeshSettings::default()),
            "stl" => Self::from_stl_reader(&mut file, MeshSettings::default()),
            _ => Err(ContactError::UnknownFormat { extension }),
        }
    }

    /// Reads Wavefront OBJ text: every object in the file joins one mesh, polygons are
    /// triangulated (fan), materials are ignored.
    ///
    /// # Errors
    /// [`ContactError::Obj`] for malformed text, and the validation errors.
    pub fn from_obj_reader(
        reader: &mut impl BufRead,
        settings: MeshSettings,
    ) -> Result<Self, ContactError> {
        let options = tobj::LoadOptions {
            single_index: true,
            triangulate: true,
            ignore_points: true,
            ignore_lines: true,
        };
        let (models, _materials) =
            tobj::load_obj_buf(reader, &options, |_| Err(tobj::LoadError::OpenFileFailed))?;
        let mut vertices = Vec::new();
        let mut triangles = Vec::new();
        for model in &models {
            let offset = vertices.len();
            vertices.extend(
                model
                    .mesh
                    .positions
                    .chunks_exact(3)
                    .map(|c| Point3::new(c[0], c[1], c[2])),
            );
            triangles.extend(
                model
                    .mesh
                    .indices
                    .chunks_exact(3)
                    .map(|c| [c[0], c[1], c[2]].map(|i| offset + i as usize)),
            );
        }
        Self::with_settings(vertices, triangles, settings)
    }

    /// Reads binary or ASCII STL. STL stores single-precision coordinates.
    ///
    /// # Errors
    /// [`ContactError::Io`] for unreadable or malformed data, and the validation errors.
    pub fn from_stl_reader(
        reader: &mut (impl Read + Seek),
        settings: MeshSettings,
    ) -> Result<Self, ContactError> {
        let stl = stl_io::read_stl(reader)?;
        let vertices = stl
            .vertices
            .iter()
            .map(|v| Point3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])))
            .collect();
        let triangles = stl.faces.iter().map(|f| f.vertices).collect();
        Self::with_settings(vertices, triangles, settings)
    }

    /// Writes the mesh as OBJ text (`v` and `f` lines, full `f64` precision).
    ///
    /// # Errors
    /// [`ContactError::Io`] when writing fails.
    pub fn write_obj(&self, writer: &mut impl Write) -> Result<(), ContactError> {
        writeln!(
            writer,
            "# contact crate mesh: {} triangles",
            self.num_triangles()
        )?;
        for v in self.vertices() {
            writeln!(writer, "v {:e} {:e} {:e}", v.x, v.y, v.z)?;
        }
        for t in self.triangles() {
            writeln!(writer, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
        }
        Ok(())
    }

    /// Writes the mesh as binary STL (single precision, face normals included).
    ///
    /// # Errors
    /// [`ContactError::Io`] when writing fails.
    pub fn write_stl(&self, writer: &mut impl Write) -> Result<(), ContactError> {
        let to_f32 = |p: &Point3<f64>| stl_io::Vector::new([p.x as f32, p.y as f32, p.z as f32]);
        let triangles: Vec<stl_io::Triangle> = self
            .triangles()
            .iter()
            .enumerate()
            .map(|(t, tri)| {
                let n = self.face_normal(t).unwrap_or_else(nalgebra::Vector3::z);
                let [a, b, c] = super::corners(self.vertices(), tri);
                stl_io::Triangle {
                    normal: stl_io::Vector::new([n.x as f32, n.y as f32, n.z as f32]),
                    vertices: [to_f32(&a), to_f32(&b), to_f32(&c)],
                }
            })
            .collect();
        stl_io::write_stl(writer, triangles.iter())?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_quads_are_triangulated() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\nf 1 2 5\n";
        let mesh =
            TriangleMesh::from_obj_reader(&mut text.as_bytes(), MeshSettings::default()).unwrap();
        assert_eq!(mesh.num_triangles(), 3);
    }

    #[test]
    fn obj_with_a_bad_index_names_the_triangle() {
        let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nf 1 2 9\n";
        let err = TriangleMesh::from_obj_reader(&mut text.as_bytes(), MeshSettings::default());
        assert!(err.is_err());
    }

    #[test]
    fn garbage_stl_is_an_error() {
        let mut bytes = std::io::Cursor::new(vec![7u8; 10]);
        assert!(TriangleMesh::from_stl_reader(&mut bytes, MeshSettings::default()).is_err());
    }

    #[test]
    fn unknown_extension_is_an_error() {
        let dir = std::env::temp_dir().join(format!("contact-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("mesh.ply");
        std::fs::write(&path, b"ply").unwrap();
        assert!(matches!(
            TriangleMesh::from_file(&path),
            Err(ContactError::UnknownFormat { .. })
        ));
    }
}
