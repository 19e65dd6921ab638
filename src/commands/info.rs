//! `raypick info`: what was loaded, as text for people or one JSON object for scripts.
//!
//! The JSON object has at least: `triangles` (world space, after instancing),
//! `vertices`, `meshes`, `primitives`, `nodes`, `instances`, `materials`, `cameras`
//! (name, kind and parameters), `bounds` (`min`, `max`, or null when nothing can be
//! hit), `attributes` (names), `skipped` (`points`, `lines`, `degenerate`) and
//! `warnings`.

use crate::cli::config::{Common, Info};
use raypick::Error;
use raypick::output::Destination;
use raypick::scene::{Projection, Scene};
use serde_json::{Value, json};

pub fn run(c: &Info, common: &Common) -> Result<(), Error> {
    // Warnings are part of the report, not repeated on stderr.
    let quiet = Common {
        quiet: true,
        ..common.clone()
    };
    let builder = super::builder(common);
    let (scene, _) = super::load_scene(&builder, &c.meshes, &quiet)?;
    let report = report(&scene);
    let names: Vec<String> = c.meshes.iter().map(|m| m.display().to_string()).collect();
    let text = if c.json {
        report.to_string()
    } else {
        human(&names.join(" "), &report)
    };
    let mut out = Destination::stdout();
    out.write(text.as_bytes())?;
    out.write(b"\n")?;
    out.finish()
}

/// The `info --json` object.
fn report(scene: &Scene) -> Value {
    let bounds = scene
        .bounds()
        .map(|b| json!({"min": v3(b.min), "max": v3(b.max)}));
    let cameras: Vec<Value> = scene
        .cameras()
        .iter()
        .map(|c| {
            let mut v = match &c.projection {
                Projection::Perspective {
                    yfov,
                    aspect_ratio,
                    znear,
                    zfar,
                } => json!({
                    "kind": "perspective", "yfov": f32_value(*yfov),
                    "aspect_ratio": aspect_ratio.map(f32_value),
                    "znear": f32_value(*znear), "zfar": zfar.map(f32_value),
                }),
                Projection::Orthographic {
                    xmag,
                    ymag,
                    znear,
                    zfar,
                } => json!({
                    "kind": "orthographic", "xmag": f32_value(*xmag),
                    "ymag": f32_value(*ymag), "znear": f32_value(*znear),
                    "zfar": f32_value(*zfar),
                }),
            };
            v["index"] = json!(c.index);
            v["name"] = json!(c.name);
            v["node"] = json!(c.node);
            v
        })
        .collect();
    let mut attributes = vec!["normal".to_string()];
    attributes.extend(
        scene
            .attributes()
            .iter()
            .map(|a| a.name.clone())
            .filter(|n| n != "normal"),
    );
    let t = &scene.tables();
    json!({
        "triangles": scene.triangles().len(),
        "vertices": t.vertices,
        "meshes": t.mesh_names.len(),
        "mesh_names": t.mesh_names,
        "primitives": t.primitives,
        "nodes": t.nodes,
        "instances": t.instances,
        "materials": t.materials,
        "cameras": cameras,
        "bounds": bounds,
        "attributes": attributes,
        "normals_in_file": scene.attribute("normal").is_some(),
        "skipped": scene.skipped(),
        "warnings": scene.warnings(),
    })
}

/// A float as JSON in its shortest f32 form (not the f64 widening of it).
pub fn f32_value(x: f32) -> Value {
    if !x.is_finite() {
        return Value::Null;
    }
    let mut b = Vec::new();
    raypick::output::push_f32(&mut b, x, true);
    serde_json::from_slice(&b).unwrap_or(Value::Null)
}

fn v3(v: glam::Vec3) -> Value {
    Value::Array(v.to_array().into_iter().map(f32_value).collect())
}

fn human(name: &str, r: &Value) -> String {
    let mut s = format!("{name}\n");
    let line = |s: &mut String, k: &str, v: &Value| s.push_str(&format!("  {k:<12} {v}\n"));
    for k in [
        "triangles",
        "vertices",
        "meshes",
        "primitives",
        "nodes",
        "instances",
    ] {
        line(&mut s, k, &r[k]);
    }
    line(
        &mut s,
        "materials",
        &json!(r["materials"].as_array().map_or(0, |a| a.len())),
    );
    line(&mut s, "attributes", &r["attributes"]);
    match &r["bounds"] {
        Value::Null => s.push_str("  bounds       none (nothing can be hit)\n"),
        b => s.push_str(&format!(
            "  bounds       min {} max {}\n",
            b["min"], b["max"]
        )),
    }
    line(&mut s, "skipped", &r["skipped"]);
    for c in r["cameras"].as_array().into_iter().flatten() {
        s.push_str(&format!("  camera       {c}\n"));
    }
    for w in r["warnings"].as_array().into_iter().flatten() {
        s.push_str(&format!(
            "  warning      {}\n",
            w.as_str().unwrap_or_default()
        ));
    }
    s.trim_end().to_string()
}
