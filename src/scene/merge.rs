//! Several mesh files as one scene.
//!
//! `raypick cast a.obj b.glb` traces one scene made of both files, as Open3D's
//! `add_triangles` and Embree's geometries allow. Triangle ids, and mesh, node,
//! instance, material and camera numbers, continue from file to file in the order
//! the files are given: a file's instance numbers start after the largest of the
//! files before it (every part of a file without instancing is instance 0), so
//! the same instance number never stands for two files. [`Scene::file_of`] tells
//! which file a part came from.
//! Attributes are matched by name: a triangle from a file without one has no
//! value for it.

use super::{Attribute, NONE, Scene, Tables};

impl Scene {
    /// The scenes of `files` (name, scene) as one. One scene comes back as it was.
    /// An attribute that two files store with different component counts is an
    /// error naming both files.
    pub fn merge(files: Vec<(String, Scene)>) -> Result<Scene, String> {
        if files.len() == 1 {
            return Ok(files.into_iter().next().expect("one").1);
        }
        let mut out = Scene::default();
        let mut attribute_file: Vec<String> = Vec::new();
        out.file_count = files.len() as u32;
        for (file, (name, scene)) in files.into_iter().enumerate() {
            out.append(file as u32, &name, scene, &mut attribute_file)?;
        }
        if !out.valid.iter().any(|v| *v) {
            out.warnings
                .push("none of the files has a triangle that can be hit: every ray misses".into());
        }
        Ok(out)
    }

    /// Appends `scene`, file number `file`, renumbering its ids past this one's.
    fn append(
        &mut self,
        file: u32,
        name: &str,
        scene: Scene,
        attribute_file: &mut Vec<String>,
    ) -> Result<(), String> {
        let before = self.triangles.len();
        let offset = |id: u32, by: usize| if id == NONE { NONE } else { id + by as u32 };
        let (parts, meshes) = (self.parts.len(), self.tables.mesh_names.len());
        let (nodes, materials) = (self.tables.node_names.len(), self.tables.materials.len());
        let instances = self.parts.iter().map(|p| p.instance + 1).max().unwrap_or(0);
        self.triangles.extend_from_slice(&scene.triangles);
        self.valid.extend_from_slice(&scene.valid);
        self.sources.extend(scene.sources.iter().map(|s| {
            let mut s = *s;
            s.part += parts as u32;
            s
        }));
        for p in &scene.parts {
            let mut p = p.clone();
            p.mesh = offset(p.mesh, meshes);
            p.node = offset(p.node, nodes);
            p.material = offset(p.material, materials);
            p.instance += instances;
            self.parts.push(p);
            self.part_files.push(file);
        }
        for mut c in scene.cameras {
            c.index = self.cameras.len();
            c.node = c.node.map(|n| n + nodes);
            self.cameras.push(c);
        }
        self.merge_attributes(
            before,
            name,
            scene.attributes,
            scene.triangles.len(),
            attribute_file,
        )?;
        let t = scene.tables;
        self.tables = Tables {
            mesh_names: [std::mem::take(&mut self.tables.mesh_names), t.mesh_names].concat(),
            node_names: [std::mem::take(&mut self.tables.node_names), t.node_names].concat(),
            materials: [std::mem::take(&mut self.tables.materials), t.materials].concat(),
            vertices: self.tables.vertices + t.vertices,
            primitives: self.tables.primitives + t.primitives,
            nodes: self.tables.nodes + t.nodes,
            instances: self.tables.instances + t.instances,
        };
        self.skipped.points += scene.skipped.points;
        self.skipped.lines += scene.skipped.lines;
        self.skipped.degenerate += scene.skipped.degenerate;
        self.warnings.extend(
            scene
                .warnings
                .iter()
                .map(|w| format!("{name}: {}", file_warning(w))),
        );
        Ok(())
    }

    /// Adds the attribute streams of a file whose `count` triangles start at
    /// triangle `before`.
    fn merge_attributes(
        &mut self,
        before: usize,
        name: &str,
        attributes: Vec<Attribute>,
        count: usize,
        attribute_file: &mut Vec<String>,
    ) -> Result<(), String> {
        for a in attributes {
            let i = match self.attributes.iter().position(|b| b.name == a.name) {
                Some(i) if self.attributes[i].components != a.components => {
                    return Err(format!(
                        "attribute {} has {} components in {} but {} in {name}",
                        a.name, self.attributes[i].components, attribute_file[i], a.components
                    ));
                }
                Some(i) => i,
                None => {
                    let mut fresh = Attribute::new(&a.name, a.kind, a.components);
                    fresh.corners = vec![[NONE; 3]; before];
                    self.attributes.push(fresh);
                    attribute_file.push(name.to_string());
                    self.attributes.len() - 1
                }
            };
            let target = &mut self.attributes[i];
            let base = (target.values.len() / target.components) as u32;
            target.values.extend_from_slice(&a.values);
            target.corners.resize(before, [NONE; 3]);
            target.corners.extend(
                a.corners
                    .iter()
                    .map(|c| c.map(|k| if k == NONE { NONE } else { k + base })),
            );
        }
        // Streams this file lacks get no value on its triangles.
        for a in &mut self.attributes {
            a.corners.resize(before + count, [NONE; 3]);
        }
        Ok(())
    }

    /// The file (its position among those merged, from 0) that `part` came from.
    pub fn file_of(&self, part: u32) -> u32 {
        self.part_files.get(part as usize).copied().unwrap_or(0)
    }

    /// How many files the scene was merged from (1 for a scene that was not).
    pub fn files(&self) -> u32 {
        self.file_count.max(1)
    }
}

/// A loader's warning about its own scene, as said of one file among several:
/// an empty file does not mean every ray misses.
pub fn file_warning(warning: &str) -> String {
    warning
        .replace(
            "the scene has no triangles: every ray misses",
            "the file has no triangles",
        )
        .replace(
            "every triangle is degenerate (zero area or non-finite): every ray misses",
            "every triangle of the file is degenerate (zero area or non-finite)",
        )
}
