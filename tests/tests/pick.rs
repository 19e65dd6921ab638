//! `raypick pick`: hit records for pixels, equal to what `render` shows there.

use crate::support::images::Exr;
use crate::support::{Scratch, fails, jsonl, ok, raypick, s};

const CAM: [&str; 8] = [
    "--eye",
    "2.5,1.7,4.1",
    "--target",
    "0.1,-0.3,0",
    "--fov",
    "47",
    "--size",
    "64x48",
];

fn pick(fx: &Scratch, extra: &[&str], stdin: Option<&str>) -> Vec<serde_json::Value> {
    let mesh = fx.scene();
    let mut args = vec!["pick", s(&mesh)];
    args.extend_from_slice(&CAM);
    args.extend_from_slice(extra);
    let mut cmd = raypick();
    cmd.args(&args);
    if let Some(text) = stdin {
        cmd.write_stdin(text);
    }
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    jsonl(&out.stdout)
}

#[test]
fn pick_equals_the_pixels_of_render() {
    let fx = Scratch::new();
    let exr = fx.path("r.exr");
    ok(&[&["render", s(&fx.scene()), "-o", s(&exr), "-q"][..], &CAM].concat());
    let e = Exr::read(&exr);
    let mut args = Vec::new();
    let pixels: Vec<(usize, usize)> = (0..48)
        .flat_map(|y| [(y, y), (63 - y, y), (32, y)])
        .collect();
    for (x, y) in &pixels {
        args.push("--pixel".to_string());
        args.push(format!("{x},{y}"));
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let records = pick(&fx, &args, None);
    assert_eq!(records.len(), pixels.len());
    let mut hits = 0;
    for (k, (r, (x, y))) in records.iter().zip(&pixels).enumerate() {
        assert_eq!(r["ray"], k);
        assert_eq!(r["pixel"], serde_json::json!([x, y]));
        let (x, y) = (*x, *y);
        if r["hit"] == false {
            assert_eq!(e.f("A", x, y), 0.0, "{x},{y}");
            continue;
        }
        hits += 1;
        let f = |v: &serde_json::Value| v.as_f64().unwrap() as f32;
        assert_eq!(
            f(&r["t"]).to_bits(),
            e.f("range", x, y).to_bits(),
            "{x},{y}"
        );
        assert_eq!(
            r["triangle"].as_u64().unwrap() as u32,
            e.u("triangle", x, y)
        );
        assert_eq!(r["mesh"].as_u64().unwrap() as u32, e.u("mesh", x, y));
        assert_eq!(f(&r["u"]), e.f("bary.U", x, y));
        assert_eq!(f(&r["v"]), e.f("bary.V", x, y));
        for (k, c) in ["P.X", "P.Y", "P.Z"].iter().enumerate() {
            assert_eq!(f(&r["position"][k]), e.f(c, x, y), "{c}");
        }
        for (k, c) in ["N.X", "N.Y", "N.Z"].iter().enumerate() {
            assert_eq!(f(&r["normal"][k]), e.f(c, x, y), "{c}");
        }
        for (k, c) in ["Ng.X", "Ng.Y", "Ng.Z"].iter().enumerate() {
            assert_eq!(f(&r["geometric_normal"][k]), e.f(c, x, y), "{c}");
        }
        for (k, c) in ["uv.U", "uv.V"].iter().enumerate() {
            assert_eq!(f(&r["texcoord_0"][k]), e.f(c, x, y), "{c}");
        }
        let facing = if r["front_facing"] == true { 1.0 } else { -1.0 };
        assert_eq!(facing, e.f("facing", x, y));
    }
    assert!(hits > 50, "{hits}");
}

#[test]
fn pixels_from_stdin() {
    let fx = Scratch::new();
    let flags = pick(&fx, &["--pixel", "10,20", "--pixel", "32,24"], None);
    let piped = pick(&fx, &[], Some("# x,y\n10,20\n\n32 24\n"));
    assert_eq!(flags, piped);
}

#[test]
fn csv_has_pixel_columns() {
    let fx = Scratch::new();
    let mesh = fx.scene();
    let out = ok(&[
        &[
            "pick",
            s(&mesh),
            "--pixel",
            "32,24",
            "--format",
            "csv",
            "--fields",
            "ray,pixel,hit,triangle",
        ][..],
        &CAM,
    ]
    .concat());
    let text = String::from_utf8(out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "ray,pixel_x,pixel_y,hit,triangle");
    assert!(lines.next().unwrap().starts_with("0,32,24,true,"), "{text}");
}

#[test]
fn query_options_apply() {
    let fx = Scratch::new();
    let all = pick(&fx, &["--pixel", "32,24", "--query", "all"], None);
    assert!(all.len() >= 2, "the box's near and far sides: {all:?}");
    assert_eq!(all[0]["hit_index"], 0);
    let count = pick(&fx, &["--pixel", "32,24", "--query", "count"], None);
    assert_eq!(count[0]["count"].as_u64().unwrap() as usize, all.len());
    let far = pick(&fx, &["--pixel", "32,24", "--tmax", "0.5"], None);
    assert_eq!(far[0]["hit"], false);
}

#[test]
fn pixels_outside_the_image_are_named() {
    let fx = Scratch::new();
    let mesh = fx.scene();
    let err = fails(&[&["pick", s(&mesh), "--pixel", "64,0"][..], &CAM].concat());
    assert!(
        err.contains("--pixel 64,0: pixel 64,0 is outside the 64x48 image"),
        "{err}"
    );
    let err = fails(&[&["pick", s(&mesh), "--pixel", "-1,3"][..], &CAM].concat());
    assert!(err.contains("--pixel -1,3"), "{err}");
    let err = fails(&[&["pick", s(&mesh), "--pixel", "a,b"][..], &CAM].concat());
    assert!(err.contains("--pixel a,b: expected a pixel X,Y"), "{err}");
    let out = raypick()
        .args([&["pick", s(&mesh)][..], &CAM].concat())
        .write_stdin("1,1\n5,99\n")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("<stdin>:2: pixel 5,99 is outside the 64x48 image"),
        "{err}"
    );
    // The record before the bad line is written.
    assert_eq!(jsonl(&out.stdout).len(), 1);
}
