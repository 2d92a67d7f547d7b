//! glTF 2.0 scenes (`.gltf` with embedded or external buffers, `.glb`): the triangle meshes of
//! the default scene's nodes with their world transforms, materials, one animation (node TRS,
//! morph-target weights, skinning), the file's camera and point light when present.
//!
//! How animation becomes the scene model: rigid motion and morph targets are sampled at
//! [`SAMPLE_RATE`] into key frames, which the GTU interpolates linearly (a rotating part moves
//! on chords between samples: at 30 samples per second and the speeds of the sample assets the
//! error is far below a pixel). Skinned meshes keep their rest pose and per-vertex joints and
//! weights; the joint matrices are sampled at the same rate and the skinning pass
//! (`shaders/skin.wgsl`, twin `golden::skin`) moves the vertices every frame before the GTU.
//! Meshes no animation reaches are static.

use super::skin::Skin;
use super::{Camera, Material, Mesh, PointLight, Scene, SceneError};
use glam::{Mat4, Quat, Vec3};
use gltf::animation::util::ReadOutputs;
use gltf::animation::{Interpolation, Property};
use std::path::Path;

/// Samples per second of animations turned into key frames.
pub const SAMPLE_RATE: f32 = 30.0;

/// Whether `arg` names a glTF file.
pub fn is_gltf_arg(arg: &str) -> bool {
    let a = arg.to_ascii_lowercase();
    a.ends_with(".gltf") || a.ends_with(".glb")
}

/// The names of a glTF file's animations (an unnamed one is listed by its index).
pub fn animation_names(path: &str) -> Result<Vec<String>, SceneError> {
    let bytes = std::fs::read(path).map_err(|e| err(path, format!("cannot read: {e}")))?;
    // The same checks as a load: the glTF crate's own validation can panic on malformed input.
    let (doc, _) = parse_checked(&bytes, path)?;
    Ok(doc.animations().enumerate().map(|(i, a)| a.name().map_or(i.to_string(), str::to_string)).collect())
}

/// Parses and validates a glTF document. gltf-json 1.4.1's validator indexes the accessor of
/// each primitive's POSITION without a bounds check (`mesh.rs`), and checks neither the node nor
/// the property of an animation channel's target, which the glTF crate then unwraps: those are
/// checked here first; and its accessor readers assert that a view's stride holds an element,
/// which is checked after (all found by fuzzing: `tests/data/fuzz/gltf/`).
fn parse_checked(bytes: &[u8], file: &str) -> Result<(gltf::Document, Option<Vec<u8>>), SceneError> {
    let g = gltf::Gltf::from_slice_without_validation(bytes)
        .map_err(|e| err(file, format!("not a readable glTF file: {e}")))?;
    let gltf::Gltf { document, blob } = g;
    let root = document.as_json();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, accessor) in &prim.attributes {
                if accessor.value() >= root.accessors.len() {
                    let semantic = match semantic {
                        gltf::json::validation::Checked::Valid(s) => format!("{s:?}"),
                        gltf::json::validation::Checked::Invalid => "(unknown)".into(),
                    };
                    return Err(err(
                        file,
                        format!(
                            "mesh {m} primitive {p}: attribute {semantic} names accessor {}, but there are {}",
                            accessor.value(),
                            root.accessors.len()
                        ),
                    ));
                }
            }
        }
    }
    for (ai, anim) in root.animations.iter().enumerate() {
        for (ci, ch) in anim.channels.iter().enumerate() {
            let what = format!("animation {ai} channel {ci}: its target");
            if ch.target.node.value() >= root.nodes.len() {
                let n = ch.target.node.value();
                return Err(err(file, format!("{what} names node {n}, but there are {}", root.nodes.len())));
            }
            if matches!(ch.target.path, gltf::json::validation::Checked::Invalid) {
                return Err(err(file, format!("{what} has an unknown path (translation, rotation, scale, weights)")));
            }
        }
    }
    let document = gltf::Document::from_json(document.into_json())
        .map_err(|e| err(file, format!("not a valid glTF file: {e}")))?;
    // The glTF crate's readers assert that a view's stride holds one element.
    for a in document.accessors() {
        if let Some(stride) = a.view().and_then(|v| v.stride()) {
            if stride < a.size() {
                return Err(err(
                    file,
                    format!(
                        "accessor {}: its view's byteStride {stride} is less than its element's {} bytes",
                        a.index(),
                        a.size()
                    ),
                ));
            }
        }
    }
    Ok((document, blob))
}

/// One animated value of a node.
struct Track {
    node: usize,
    property: Property,
    interpolation: Interpolation,
    times: Vec<f32>,
    /// Per key, the value's components (3 for T/S, 4 for R, one per target for weights); three
    /// times that for cubic splines (in-tangent, value, out-tangent).
    values: Vec<Vec<f32>>,
}

impl Track {
    /// The value at time `t`.
    fn at(&self, t: f32) -> Vec<f32> {
        let n = self.times.len();
        let cubic = self.interpolation == Interpolation::CubicSpline;
        let value = |k: usize| -> Vec<f32> {
            if cubic {
                let c = self.values[k].len() / 3;
                self.values[k][c..2 * c].to_vec()
            } else {
                self.values[k].clone()
            }
        };
        if t <= self.times[0] || n == 1 {
            return value(0);
        }
        if t >= self.times[n - 1] {
            return value(n - 1);
        }
        let i = self.times.partition_point(|&k| k <= t);
        let (t0, t1) = (self.times[i - 1], self.times[i]);
        let dt = t1 - t0;
        let u = (t - t0) / dt;
        match self.interpolation {
            Interpolation::Step => value(i - 1),
            Interpolation::Linear => {
                let (a, b) = (value(i - 1), value(i));
                if self.property == Property::Rotation {
                    let qa = Quat::from_slice(&a);
                    let qb = Quat::from_slice(&b);
                    qa.slerp(qb, u).to_array().to_vec()
                } else {
                    a.iter().zip(&b).map(|(x, y)| x + u * (y - x)).collect()
                }
            }
            Interpolation::CubicSpline => {
                let c = self.values[i].len() / 3;
                let (p0, m0) = (&self.values[i - 1][c..2 * c], &self.values[i - 1][2 * c..]);
                let (p1, m1) = (&self.values[i][c..2 * c], &self.values[i][..c]);
                let (u2, u3) = (u * u, u * u * u);
                let v: Vec<f32> = (0..c)
                    .map(|j| {
                        (2.0 * u3 - 3.0 * u2 + 1.0) * p0[j]
                            + (u3 - 2.0 * u2 + u) * dt * m0[j]
                            + (-2.0 * u3 + 3.0 * u2) * p1[j]
                            + (u3 - u2) * dt * m1[j]
                    })
                    .collect();
                if self.property == Property::Rotation {
                    Quat::from_slice(&v).normalize().to_array().to_vec()
                } else {
                    v
                }
            }
        }
    }
}

/// A primitive's skin: the skin's index, and per vertex four joints and weights.
type InstanceSkin = (usize, Vec<[u32; 4]>, Vec<[f32; 4]>);

/// Node world matrices and animated morph weights at one time.
type Pose = (Vec<Mat4>, Vec<Option<Vec<f32>>>);

/// One mesh primitive placed by a node.
struct Instance {
    name: String,
    node: usize,
    indices: Vec<[u32; 3]>,
    positions: Vec<Vec3>,
    /// Morph targets' position offsets, and the mesh's default weights.
    targets: Vec<Vec<Vec3>>,
    weights: Vec<f32>,
    /// The file's vertex normals and their morph targets' offsets; empty when the file has none
    /// or when a target moves positions without saying how the normals move.
    normals: Vec<Vec3>,
    normal_targets: Vec<Vec<Vec3>>,
    skin: Option<InstanceSkin>,
    material: usize,
}

/// The file's content, ready to be sampled at any time.
struct Doc {
    name: String,
    /// Per node: rest TRS, children.
    trs: Vec<(Vec3, Quat, Vec3)>,
    children: Vec<Vec<usize>>,
    roots: Vec<usize>,
    tracks: Vec<Track>,
    /// Per skin: joint nodes and inverse bind matrices.
    skins: Vec<(Vec<usize>, Vec<Mat4>)>,
    /// Per node: whether a track animates it, and its parent (`usize::MAX` for a root).
    animated: Vec<bool>,
    parent: Vec<usize>,
    /// The last key time of any track.
    duration: f32,
}

impl Doc {
    /// World matrices of every node at time `t`, and the animated morph weights per node.
    fn pose(&self, t: f32) -> Pose {
        let mut trs = self.trs.clone();
        let mut weights = vec![None; trs.len()];
        for tr in &self.tracks {
            let v = tr.at(t);
            let n = &mut trs[tr.node];
            match tr.property {
                Property::Translation => n.0 = Vec3::from_slice(&v),
                Property::Rotation => n.1 = Quat::from_slice(&v).normalize(),
                Property::Scale => n.2 = Vec3::from_slice(&v),
                Property::MorphTargetWeights => weights[tr.node] = Some(v),
            }
        }
        let mut world = vec![Mat4::IDENTITY; trs.len()];
        let mut stack: Vec<(usize, Mat4)> = self.roots.iter().map(|&r| (r, Mat4::IDENTITY)).collect();
        while let Some((n, parent)) = stack.pop() {
            let (t, r, s) = trs[n];
            let m = parent * Mat4::from_scale_rotation_translation(s, r, t);
            world[n] = m;
            stack.extend(self.children[n].iter().map(|&c| (c, m)));
        }
        (world, weights)
    }
}

fn err(file: &str, what: impl Into<String>) -> SceneError {
    SceneError::Invalid { scene: file.to_string(), what: what.into() }
}

/// Reads a glTF file. `animation` picks one by name or index (default: the first). Malformed
/// input is an error naming the file, never a panic (one inside the glTF reader is caught).
pub fn load(path: &str, animation: Option<&str>) -> Result<Scene, SceneError> {
    let bytes = std::fs::read(path).map_err(|e| err(path, format!("cannot read: {e}")))?;
    guarded(path, || load_unguarded(&bytes, path, Path::new(path).parent(), animation))
}

/// Reads a glTF document (`.gltf` text or `.glb`) from memory; `origin` names it in errors. Its
/// buffers must be embedded (a data URI or the GLB blob): there is no folder to find files in.
pub fn load_slice(bytes: &[u8], origin: &str, animation: Option<&str>) -> Result<Scene, SceneError> {
    guarded(origin, || load_unguarded(bytes, origin, None, animation))
}

/// A panic inside the glTF reader, as an error naming the file.
fn guarded(file: &str, f: impl FnOnce() -> Result<Scene, SceneError>) -> Result<Scene, SceneError> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(_) => Err(err(file, "the glTF reader failed on malformed data")),
    }
}

/// The steps of [`load`]: the document's materials, animation, node tree and skins, then the
/// mesh primitives the scene reaches, sampled into meshes, then the camera and light. External
/// buffers are looked up in `base`.
fn load_unguarded(bytes: &[u8], file: &str, base: Option<&Path>, animation: Option<&str>) -> Result<Scene, SceneError> {
    let (doc, blob) = parse_checked(bytes, file)?;
    let buffers =
        gltf::import_buffers(&doc, base, blob).map_err(|e| err(file, format!("cannot load its buffers: {e}")))?;
    let doc = &doc;
    let materials = read_materials(doc);
    let tracks = match choose_animation(file, doc, animation)? {
        Some(a) => read_tracks(file, &a, &buffers)?,
        None => Vec::new(),
    };
    let d = read_doc(file, doc, tracks, &buffers)?;
    let found = read_instances(file, doc, &d, materials.len() - 1, &buffers)?;
    let poses = Poses::sample(&d);
    let meshes = found.instances.iter().zip(&found.moving).map(|(inst, &moves)| poses.mesh(&d, inst, moves)).collect();
    let mut scene = Scene {
        name: d.name.clone(),
        meshes,
        materials,
        camera: Camera { eye: [0.0, 0.0, 1.0], target: [0.0; 3], up: [0.0, 1.0, 0.0], fov_y_deg: 45.0, keys: vec![] },
        light: None,
        duration_s: d.duration.max(1.0 / SAMPLE_RATE),
    };
    // Indices and positions are checked before anything reads the triangles (the camera
    // framing does): the error then names the mesh and element instead of a panic.
    scene.validate()?;
    place_camera_and_light(&mut scene, &poses.poses[0].0, found.camera, found.light);
    if let Some((ni, _)) = found.camera {
        // The camera came from a node: say which, in the file's terms.
        super::error::check_camera(&scene.camera).map_err(|what| SceneError::Invalid {
            scene: scene.name.clone(),
            what: format!("node {ni}'s perspective camera (yfov and world transform at time 0): {what}"),
        })?;
    }
    scene.validate()?;
    Ok(scene)
}

/// The buffer reader the glTF crate's accessors take.
fn reader_of<'s>(
    buffers: &'s [gltf::buffer::Data],
) -> impl Clone + for<'a> Fn(gltf::Buffer<'a>) -> Option<&'s [u8]> + 's {
    move |b| buffers.get(b.index()).map(|d| &d.0[..])
}

/// Materials: base colour, and a reflectivity from metallic and roughness; a default one last.
fn read_materials(doc: &gltf::Document) -> Vec<(String, Material)> {
    let mut materials: Vec<(String, Material)> = doc
        .materials()
        .enumerate()
        .map(|(i, m)| {
            let pbr = m.pbr_metallic_roughness();
            let c = pbr.base_color_factor();
            let refl = (pbr.metallic_factor() * (1.0 - pbr.roughness_factor())).clamp(0.0, 1.0);
            let name = m.name().map_or(format!("material {i}"), str::to_string);
            (name, Material { base_color: [c[0], c[1], c[2]].map(|x| x.clamp(0.0, 1.0)), reflectivity: refl })
        })
        .collect();
    materials.push(("default".into(), Material { base_color: [0.7, 0.7, 0.72], reflectivity: 0.0 }));
    materials
}

/// The animation asked for by name or index, or the first; an unknown one is an error that
/// lists the file's.
fn choose_animation<'a>(
    file: &str,
    doc: &'a gltf::Document,
    animation: Option<&str>,
) -> Result<Option<gltf::Animation<'a>>, SceneError> {
    let anims: Vec<gltf::Animation> = doc.animations().collect();
    let Some(a) = animation else { return Ok(anims.into_iter().next()) };
    let found =
        anims.iter().position(|x| x.name() == Some(a)).or_else(|| a.parse::<usize>().ok().filter(|&i| i < anims.len()));
    match found {
        Some(i) => Ok(anims.into_iter().nth(i)),
        None => {
            let names: Vec<String> =
                anims.iter().enumerate().map(|(i, x)| x.name().map_or(i.to_string(), str::to_string)).collect();
            Err(err(
                file,
                format!(
                    "no animation {a:?}; the file has {}",
                    if names.is_empty() { "none".into() } else { names.join(", ") }
                ),
            ))
        }
    }
}

/// A channel's input and output accessors have the types the glTF spec gives its property:
/// the glTF crate's readers otherwise reach `unreachable!` or read past an element (found by
/// fuzzing: `tests/data/fuzz/gltf/`).
fn check_channel_accessors(file: &str, ci: usize, ch: &gltf::animation::Channel) -> Result<(), SceneError> {
    use gltf::accessor::{DataType as T, Dimensions as D};
    use gltf::animation::Property;
    let (input, output) = (ch.sampler().input(), ch.sampler().output());
    let normalized = [T::I8, T::U8, T::I16, T::U16, T::F32];
    let ok_out = match ch.target().property() {
        Property::Translation | Property::Scale => output.dimensions() == D::Vec3 && output.data_type() == T::F32,
        Property::Rotation => output.dimensions() == D::Vec4 && normalized.contains(&output.data_type()),
        Property::MorphTargetWeights => output.dimensions() == D::Scalar && normalized.contains(&output.data_type()),
    };
    if input.dimensions() != D::Scalar || input.data_type() != T::F32 {
        return Err(err(
            file,
            format!("animation channel {ci}: its input accessor {} is not scalar float times", input.index()),
        ));
    }
    if !ok_out {
        return Err(err(
            file,
            format!(
                "animation channel {ci}: output accessor {} ({:?} of {:?}) does not fit its {:?} target",
                output.index(),
                output.dimensions(),
                output.data_type(),
                ch.target().property()
            ),
        ));
    }
    Ok(())
}

/// An animation's channels as tracks, each checked: finite, ordered times and a whole number
/// of finite values per key.
fn read_tracks(file: &str, a: &gltf::Animation, buffers: &[gltf::buffer::Data]) -> Result<Vec<Track>, SceneError> {
    let mut tracks = Vec::new();
    for (ci, ch) in a.channels().enumerate() {
        check_channel_accessors(file, ci, &ch)?;
        let r = ch.reader(reader_of(buffers));
        let times: Vec<f32> =
            r.read_inputs().ok_or_else(|| err(file, format!("animation channel {ci}: no input times")))?.collect();
        let outs = r.read_outputs().ok_or_else(|| err(file, format!("animation channel {ci}: no outputs")))?;
        let flat: Vec<f32> = match outs {
            ReadOutputs::Translations(it) | ReadOutputs::Scales(it) => it.flatten().collect(),
            ReadOutputs::Rotations(it) => it.into_f32().flatten().collect(),
            ReadOutputs::MorphTargetWeights(it) => it.into_f32().collect(),
        };
        if times.is_empty() || times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] < w[0]) {
            return Err(err(file, format!("animation channel {ci}: bad input times")));
        }
        let per_key = flat.len() / times.len();
        if per_key == 0 || !flat.len().is_multiple_of(times.len()) || flat.iter().any(|x| !x.is_finite()) {
            return Err(err(file, format!("animation channel {ci}: {} values for {} times", flat.len(), times.len())));
        }
        tracks.push(Track {
            node: ch.target().node().index(),
            property: ch.target().property(),
            interpolation: ch.sampler().interpolation(),
            values: flat.chunks(per_key).map(<[f32]>::to_vec).collect(),
            times,
        });
    }
    Ok(tracks)
}

/// The node tree (rest transforms, children, parents, which nodes are animated), the default
/// scene's roots and the skins.
fn read_doc(
    file: &str,
    doc: &gltf::Document,
    tracks: Vec<Track>,
    buffers: &[gltf::buffer::Data],
) -> Result<Doc, SceneError> {
    let scene =
        doc.default_scene().or_else(|| doc.scenes().next()).ok_or_else(|| err(file, "the file has no scene"))?;
    let n_nodes = doc.nodes().len();
    let mut trs = Vec::with_capacity(n_nodes);
    let mut children: Vec<Vec<usize>> = Vec::with_capacity(n_nodes);
    for n in doc.nodes() {
        let (t, r, s) = n.transform().decomposed();
        trs.push((Vec3::from(t), Quat::from_array(r), Vec3::from(s)));
        children.push(n.children().map(|c| c.index()).collect());
    }
    let skins = doc
        .skins()
        .map(|s| {
            let joints: Vec<usize> = s.joints().map(|j| j.index()).collect();
            let ibm: Vec<Mat4> = match s.reader(reader_of(buffers)).read_inverse_bind_matrices() {
                Some(it) => it.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
                None => vec![Mat4::IDENTITY; joints.len()],
            };
            (joints, ibm)
        })
        .collect::<Vec<_>>();
    for (i, (j, ibm)) in skins.iter().enumerate() {
        if j.len() != ibm.len() {
            return Err(err(file, format!("skin {i}: {} joints but {} inverse bind matrices", j.len(), ibm.len())));
        }
    }
    let mut animated = vec![false; n_nodes];
    for t in &tracks {
        animated[t.node] = true;
    }
    // Each node's parent (usize::MAX for roots), for the walks up from a skin's joints.
    let mut parent = vec![usize::MAX; n_nodes];
    for (p, cs) in children.iter().enumerate() {
        for &c in cs {
            parent[c] = p;
        }
    }
    let duration = tracks.iter().map(|t| *t.times.last().unwrap_or(&0.0)).fold(0.0f32, f32::max);
    let roots = scene.nodes().map(|n| n.index()).collect();
    Ok(Doc { name: file.to_string(), trs, children, roots, tracks, skins, animated, parent, duration })
}

/// What the walk over the scene's nodes finds.
struct Found {
    instances: Vec<Instance>,
    /// Per instance: whether an animation moves it.
    moving: Vec<bool>,
    /// The first perspective camera (node, vertical field of view in degrees) and point light
    /// (node, intensity).
    camera: Option<(usize, f32)>,
    light: Option<(usize, f32)>,
}

/// Every triangle primitive of every node reached from the scene's roots, with whether any
/// animated node is on its path (or among its skin's joints), and the first camera and light.
fn read_instances(
    file: &str,
    doc: &gltf::Document,
    d: &Doc,
    default_material: usize,
    buffers: &[gltf::buffer::Data],
) -> Result<Found, SceneError> {
    let mut found = Found { instances: Vec::new(), moving: Vec::new(), camera: None, light: None };
    let mut stack: Vec<(usize, bool)> = d.roots.iter().map(|&r| (r, d.animated[r])).collect();
    while let Some((ni, anim_path)) = stack.pop() {
        let node = doc.nodes().nth(ni).expect("node index from the document");
        if let Some(c) = node.camera() {
            if let gltf::camera::Projection::Perspective(p) = c.projection() {
                found.camera.get_or_insert((ni, p.yfov().to_degrees()));
            }
        }
        if let Some(l) = node.light() {
            if matches!(l.kind(), gltf::khr_lights_punctual::Kind::Point) {
                found.light.get_or_insert((ni, l.intensity()));
            }
        }
        stack.extend(node.children().map(|c| (c.index(), anim_path || d.animated[c.index()])));
        let Some(mesh) = node.mesh() else { continue };
        for (pi, prim) in mesh.primitives().enumerate() {
            let inst = read_primitive(file, &node, &mesh, pi, &prim, d, default_material, buffers)?;
            let skin_moves = inst
                .skin
                .as_ref()
                .is_some_and(|(s, _, _)| d.skins[*s].0.iter().any(|&j| animated_path(&d.parent, &d.animated, j)));
            let morph_moves = !inst.targets.is_empty()
                && d.tracks.iter().any(|t| t.node == ni && t.property == Property::MorphTargetWeights);
            found.moving.push(anim_path || skin_moves || morph_moves);
            found.instances.push(inst);
        }
    }
    if found.instances.is_empty() {
        return Err(err(file, "the scene has no triangle meshes"));
    }
    Ok(found)
}

/// One triangle primitive of a node's mesh: positions, indices, morph targets and skin, each
/// checked against the others; an error names the mesh, the primitive and the element.
#[allow(clippy::too_many_arguments)]
fn read_primitive(
    file: &str,
    node: &gltf::Node,
    mesh: &gltf::Mesh,
    pi: usize,
    prim: &gltf::Primitive,
    d: &Doc,
    default_material: usize,
    buffers: &[gltf::buffer::Data],
) -> Result<Instance, SceneError> {
    let pname = format!("{} primitive {pi}", mesh.name().map_or(format!("mesh {}", mesh.index()), str::to_string));
    if prim.mode() != gltf::mesh::Mode::Triangles {
        return Err(err(file, format!("{pname}: unsupported primitive mode {:?} (only triangles)", prim.mode())));
    }
    let r = prim.reader(reader_of(buffers));
    let positions: Vec<Vec3> =
        r.read_positions().ok_or_else(|| err(file, format!("{pname}: no positions")))?.map(Vec3::from).collect();
    // As stored: after the node transforms a NaN or inf spreads to other components.
    if let Some((vi, p)) = positions.iter().enumerate().find(|(_, p)| !p.is_finite()) {
        return Err(err(file, format!("{pname}: vertex {vi} is not finite: {:?}", p.to_array())));
    }
    let flat: Vec<u32> = match r.read_indices() {
        Some(ix) => ix.into_u32().collect(),
        None => (0..positions.len() as u32).collect(),
    };
    if !flat.len().is_multiple_of(3) {
        return Err(err(file, format!("{pname}: {} indices is not a whole number of triangles", flat.len())));
    }
    let indices: Vec<[u32; 3]> = flat.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    let zero = || vec![Vec3::ZERO; positions.len()];
    let mut normals_move = true;
    let (targets, normal_targets): (Vec<Vec<Vec3>>, Vec<Vec<Vec3>>) = r
        .read_morph_targets()
        .map(|(p, n, _)| {
            normals_move &= n.is_some() || p.is_none();
            (
                p.map_or_else(zero, |it| it.map(Vec3::from).collect()),
                n.map_or_else(zero, |it| it.map(Vec3::from).collect()),
            )
        })
        .unzip();
    if targets.iter().chain(&normal_targets).any(|t| t.len() != positions.len()) {
        return Err(err(file, format!("{pname}: a morph target's vertex count differs from the mesh's")));
    }
    let mut normals: Vec<Vec3> = r.read_normals().map_or_else(Vec::new, |it| it.map(Vec3::from).collect());
    if !normals.is_empty() && normals.len() != positions.len() {
        return Err(err(file, format!("{pname}: {} normals for {} vertices", normals.len(), positions.len())));
    }
    for (what, ns) in std::iter::once(("normal".to_string(), &normals))
        .chain(normal_targets.iter().enumerate().map(|(ti, t)| (format!("morph target {ti}'s normal"), t)))
    {
        if let Some((vi, n)) = ns.iter().enumerate().find(|(_, n)| !n.is_finite()) {
            return Err(err(file, format!("{pname}: {what} {vi} is not finite: {:?}", n.to_array())));
        }
    }
    if !normals_move {
        normals.clear();
    }
    let weights = mesh.weights().map_or(vec![0.0; targets.len()], <[f32]>::to_vec);
    let skin = match (node.skin(), r.read_joints(0), r.read_weights(0)) {
        (Some(s), Some(j), Some(w)) => {
            let joints: Vec<[u32; 4]> = j.into_u16().map(|x| x.map(u32::from)).collect();
            let weights: Vec<[f32; 4]> = w.into_f32().collect();
            let nj = d.skins[s.index()].0.len() as u32;
            if joints.len() != positions.len() || weights.len() != positions.len() {
                return Err(err(file, format!("{pname}: joints or weights do not cover every vertex")));
            }
            if let Some((v, _)) = joints.iter().enumerate().find(|(_, j)| j.iter().any(|&x| x >= nj)) {
                return Err(err(file, format!("{pname}: vertex {v} uses a joint beyond the skin's {nj}")));
            }
            Some((s.index(), joints, weights))
        }
        _ => None,
    };
    Ok(Instance {
        name: pname,
        node: node.index(),
        indices,
        positions,
        targets,
        weights,
        normals,
        normal_targets,
        skin,
        material: prim.material().index().unwrap_or(default_material),
    })
}

/// The animation sampled at [`SAMPLE_RATE`]: the times and each time's pose.
struct Poses {
    times: Vec<f32>,
    poses: Vec<Pose>,
}

impl Poses {
    fn sample(d: &Doc) -> Poses {
        let samples = if d.duration > 0.0 { (d.duration * SAMPLE_RATE).ceil() as usize + 1 } else { 1 };
        let times: Vec<f32> = (0..samples).map(|i| (i as f32 / SAMPLE_RATE).min(d.duration)).collect();
        let poses = times.iter().map(|&t| d.pose(t)).collect();
        Poses { times, poses }
    }

    /// An instance as a mesh: key frames of its world-space positions at every sample (one if
    /// it does not move), or for a skinned mesh its rest pose with the joint matrices sampled.
    fn mesh(&self, d: &Doc, inst: &Instance, moves: bool) -> Mesh {
        let morph = |base: &[Vec3], targets: &[Vec<Vec3>], weights: &Option<Vec<f32>>| -> Vec<Vec3> {
            let w = weights.as_ref().unwrap_or(&inst.weights);
            let mut p = base.to_vec();
            for (t, &wt) in targets.iter().zip(w) {
                if wt != 0.0 {
                    for (q, o) in p.iter_mut().zip(t) {
                        *q += *o * wt;
                    }
                }
            }
            p
        };
        let morphed = |w: &Option<Vec<f32>>| morph(&inst.positions, &inst.targets, w);
        let has_normals = !inst.normals.is_empty();
        let morphed_normals = |w: &Option<Vec<f32>>| morph(&inst.normals, &inst.normal_targets, w);
        let keys = if moves { self.times.len() } else { 1 };
        let (key_frames, times, skin, normals) = if let Some((si, joints, weights)) = &inst.skin {
            let (jn, ibm) = &d.skins[*si];
            let matrices: Vec<Vec<[f32; 16]>> = self.poses[..keys]
                .iter()
                .map(|(world, _)| jn.iter().zip(ibm).map(|(&j, b)| (world[j] * *b).to_cols_array()).collect())
                .collect();
            let skin =
                Skin { joints: joints.clone(), weights: weights.clone(), matrices, times: self.times[..keys].to_vec() };
            let rest_normals =
                if has_normals { vec![morphed_normals(&self.poses[0].1[inst.node])] } else { Vec::new() };
            (vec![morphed(&self.poses[0].1[inst.node])], vec![0.0], Some(Box::new(skin)), rest_normals)
        } else {
            let key_frames: Vec<Vec<Vec3>> = self.poses[..keys]
                .iter()
                .map(|(world, w)| {
                    let m = world[inst.node];
                    morphed(&w[inst.node]).iter().map(|p| m.transform_point3(*p)).collect()
                })
                .collect();
            // Normals go through the inverse transpose, so non-uniform scale keeps them normal.
            let normals: Vec<Vec<Vec3>> = if has_normals {
                self.poses[..keys]
                    .iter()
                    .map(|(world, w)| {
                        let nm = glam::Mat3::from_mat4(world[inst.node]).inverse().transpose();
                        morphed_normals(&w[inst.node]).iter().map(|n| nm * *n).collect()
                    })
                    .collect()
            } else {
                Vec::new()
            };
            (key_frames, self.times[..keys].to_vec(), None, normals)
        };
        Mesh {
            name: inst.name.clone(),
            indices: inst.indices.clone(),
            key_frames,
            times,
            material: inst.material,
            is_static: !moves,
            skin,
            normals,
        }
    }
}

/// The file's camera and light when it has them (at the first pose), else a camera framing
/// the first pose's triangles and a light above and behind it.
fn place_camera_and_light(
    scene: &mut Scene,
    world0: &[Mat4],
    camera: Option<(usize, f32)>,
    light: Option<(usize, f32)>,
) {
    let tris = scene.triangles_at(0.0);
    let (lo, hi) = tris.iter().flatten().fold((Vec3::MAX, Vec3::MIN), |(l, h), p| (l.min(*p), h.max(*p)));
    let (centre, size) = ((lo + hi) * 0.5, (hi - lo).length().max(1e-6));
    let (eye, target, up, fov) = match camera {
        Some((ni, fov)) => {
            let m = world0[ni];
            let eye = m.transform_point3(Vec3::ZERO);
            (eye, eye + m.transform_vector3(-Vec3::Z), m.transform_vector3(Vec3::Y).normalize_or(Vec3::Y), fov)
        }
        None => {
            let fov = 45.0f32;
            let dist = 0.5 * size / (0.5 * fov.to_radians()).tan() * 1.1;
            (centre + Vec3::new(0.0, 0.35, 1.0).normalize() * dist, centre, Vec3::Y, fov)
        }
    };
    scene.camera =
        Camera { eye: eye.to_array(), target: target.to_array(), up: up.to_array(), fov_y_deg: fov, keys: vec![] };
    scene.light = Some(match light {
        Some((ni, intensity)) => PointLight {
            position: world0[ni].transform_point3(Vec3::ZERO).to_array(),
            intensity: intensity.clamp(0.0, 1.0).max(0.5),
        },
        None => {
            let dist = (eye - centre).length();
            PointLight { position: (eye + Vec3::new(0.3, 1.0, 0.2) * dist).to_array(), intensity: 1.0 }
        }
    });
}

/// Whether node `n` or one of its ancestors is animated.
fn animated_path(parent: &[usize], animated: &[bool], n: usize) -> bool {
    let mut x = n;
    loop {
        if animated[x] {
            return true;
        }
        if parent[x] == usize::MAX {
            return false;
        }
        x = parent[x];
    }
}
