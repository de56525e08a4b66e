//! The files a scene reads (its own file, its slide images, its mesh files, the base colour
//! textures of the meshes it bakes textures onto), so that a bake can refuse an output path that
//! is one of them: `output.file = "screen.gltf"` beside a mesh `screen.gltf`, `-o x.glb` on a
//! scene file named `x.glb`, or a `[[texture]]`'s PNG (`file`, or `<stem>.<surface>.png`) on the
//! mesh's own `map_Kd` picture, would replace the input.
//!
//! Two paths are the same file when both exist and have the same device and inode (on Unix; so
//! hard links and symbolic links are caught), or the same canonical path elsewhere.

use std::path::{Path, PathBuf};

use super::{Scene, SurfaceKind};
use crate::surface::asset::ImageSource;

impl Scene {
    /// Every file the scene reads, in file order: the scene file, the slide images, the mesh
    /// files (as [`Scene::image_files`] and the surfaces hold them), then the base colour
    /// texture files (OBJ `map_Kd`, glTF image URIs) of the meshes a `[[texture]]` bakes onto,
    /// which `base = "keep"` reads (a mesh no texture bakes onto is read for its triangles
    /// only; its images are not opened, and no output is written under their names but a
    /// texture's PNG, so these are the ones an output could replace).
    pub fn input_files(&self) -> Vec<&Path> {
        let meshes = self.surfaces.iter().filter_map(|s| match &s.kind {
            SurfaceKind::Mesh { file, .. } => Some(file.as_path()),
            _ => None,
        });
        let base_images = self
            .textures
            .iter()
            .filter_map(|t| t.asset.as_ref())
            .flat_map(|a| &a.asset.parts)
            .filter_map(|p| match &p.base_color_texture {
                Some(ImageSource::File(f)) => Some(f.as_path()),
                _ => None,
            });
        std::iter::once(self.path.as_path())
            .chain(self.image_files.iter().map(PathBuf::as_path))
            .chain(meshes)
            .chain(base_images)
            .collect()
    }

    /// The input file that writing to `output` would replace, if any.
    pub fn input_at(&self, output: &Path) -> Option<&Path> {
        self.input_files()
            .into_iter()
            .find(|input| same_file(input, output))
    }
}

/// Whether `a` and `b` are one existing file (see the module doc).
pub fn same_file(a: &Path, b: &Path) -> bool {
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        ma.dev() == mb.dev() && ma.ino() == mb.ino()
    }
    #[cfg(not(unix))]
    {
        let _ = (ma, mb);
        match (a.canonicalize(), b.canonicalize()) {
            (Ok(ca), Ok(cb)) => ca == cb,
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_file_follows_links_and_needs_both_to_exist() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a.glb");
        let b = dir.path().join("b.glb");
        std::fs::write(&a, b"a").unwrap();
        std::fs::write(&b, b"a").unwrap();
        assert!(same_file(&a, &a));
        assert!(same_file(&a, &dir.path().join(".").join("a.glb")));
        assert!(!same_file(&a, &b), "equal bytes, two files");
        assert!(!same_file(&a, &dir.path().join("missing.glb")));
        #[cfg(unix)]
        {
            let link = dir.path().join("link.glb");
            std::os::unix::fs::symlink(&a, &link).unwrap();
            assert!(same_file(&a, &link));
            let hard = dir.path().join("hard.glb");
            std::fs::hard_link(&a, &hard).unwrap();
            assert!(same_file(&hard, &a));
        }
    }
}
