//! Output records, through the binary: CSV headers and vector columns, the format
//! picked by the output file's extension, field and attribute selection, the
//! queries (closest, all, count) and what changes them (misses, tmin, tmax, line,
//! cull, kernel), OBJ provenance (polygon ids, object and material names), and
//! JSON output that stays valid when a bad ray stops the run.

use crate::support::records::records;
use crate::support::scenes::sphere_mesh;
use crate::support::{Scratch, cast, fixture, raypick};

#[test]
fn csv_output_has_a_header_vector_columns_and_empty_misses() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let out = cast(
        &m,
        &["--format", "csv", "--fields", "ray,hit,t,position,normal"],
        "0,0,5,0,0,-1\n0,3,5,0,0,-1\n",
    )
    .success()
    .get_output()
    .stdout
    .clone();
    let text = String::from_utf8(out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "ray,hit,t,position_x,position_y,position_z,normal_x,normal_y,normal_z"
    );
    assert!(lines[1].starts_with("0,true,4"));
    assert_eq!(lines[2], "1,false,,,,,,,");
}

#[test]
fn output_file_extension_picks_the_format() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let out = dir.path("hits.csv");
    cast(&m, &["-o", out.to_str().unwrap()], "0,0,5,0,0,-1\n").success();
    assert!(std::fs::read_to_string(&out).unwrap().starts_with("ray,"));
}

#[test]
fn fields_and_attributes_select_and_order() {
    let m = fixture("obj/tobj/quad.obj");
    let out = cast(
        &m,
        &["--fields", "t,ray,texcoord_0", "--format", "csv"],
        "0.5,0.5,1,0,0,-1\n",
    )
    .get_output()
    .stdout
    .clone();
    let text = String::from_utf8(out).unwrap();
    assert!(
        text.starts_with("t,ray,texcoord_0_x,texcoord_0_y\n"),
        "{text}"
    );
    let out = cast(&m, &["--attributes", "none"], "0.5,0.5,1,0,0,-1\n")
        .success()
        .get_output()
        .stdout
        .clone();
    assert!(!String::from_utf8_lossy(&out).contains("\"normal\""));
    cast(&m, &["--fields", "ray,bogus"], "")
        .code(2)
        .stderr(predicates::str::contains("bogus"));
    cast(&m, &["--attributes", "color_7"], "")
        .code(2)
        .stderr(predicates::str::contains("color_7"));
}

#[test]
fn query_all_lists_every_hit_sorted_and_count_is_even_from_outside() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let r = records(
        &cast(&m, &["--query", "all"], "0.1,0,5,0,0,-1\n0,5,5,0,0,-1\n")
            .success()
            .get_output()
            .stdout,
    );
    assert_eq!(r.len(), 3);
    assert_eq!((r[0].hit_index, r[1].hit_index), (Some(0), Some(1)));
    assert!(r[0].t < r[1].t);
    assert_eq!(
        (r[0].front_facing, r[1].front_facing),
        (Some(true), Some(false))
    );
    assert!(!r[2].hit && r[2].ray == 1);
    let out = cast(
        &m,
        &["--query", "count"],
        "0.1,0,5,0,0,-1\n0,0,0,0,0,1\n0,5,5,0,0,-1\n",
    )
    .success()
    .get_output()
    .stdout
    .clone();
    assert_eq!(
        String::from_utf8(out).unwrap(),
        "{\"ray\":0,\"count\":2}\n{\"ray\":1,\"count\":1}\n{\"ray\":2,\"count\":0}\n"
    );
    // Through a vertex of the closed mesh: still two crossings.
    let v = sphere_mesh().positions[5];
    let line = format!(
        "{},{},{},{},{},{}\n",
        v.x * 3.0,
        v.y * 3.0,
        v.z * 3.0,
        -v.x,
        -v.y,
        -v.z
    );
    let out = cast(&m, &["--query", "count", "--format", "csv"], &line)
        .success()
        .get_output()
        .stdout
        .clone();
    assert_eq!(String::from_utf8(out).unwrap(), "ray,count\n0,2\n");
}

#[test]
fn misses_drop_tmin_tmax_line_and_cull() {
    let dir = Scratch::new();
    let m = dir.sphere();
    let rays = "0,0,5,0,0,-1\n0,5,5,0,0,-1\n";
    assert_eq!(
        records(
            &cast(&m, &["--misses", "drop"], rays)
                .success()
                .get_output()
                .stdout
        )
        .len(),
        1
    );
    // tmax before the sphere: a miss.
    let r = records(
        &cast(&m, &["--tmax", "3"], "0,0,5,0,0,-1\n")
            .success()
            .get_output()
            .stdout,
    );
    assert!(!r[0].hit);
    // Behind the ray: only with --line or a negative tmin (seed 4.1).
    let behind = "0,0,5,0,0,1\n";
    assert!(!records(&cast(&m, &[], behind).success().get_output().stdout)[0].hit);
    let r = records(&cast(&m, &["--line"], behind).success().get_output().stdout);
    assert!(r[0].hit && r[0].t.unwrap() < -5.9, "{:?}", r[0].t);
    let r = records(
        &cast(&m, &["--tmin", "-inf"], behind)
            .success()
            .get_output()
            .stdout,
    );
    assert!(r[0].t.unwrap() < -5.9);
    // From inside every hit is a back face: culling back faces leaves nothing.
    let inside = "0,0,0,0,0,1\n";
    let culled = records(
        &cast(&m, &["--cull", "back"], inside)
            .success()
            .get_output()
            .stdout,
    );
    assert!(!culled[0].hit);
    assert!(
        records(
            &cast(&m, &["--cull", "front"], inside)
                .success()
                .get_output()
                .stdout
        )[0]
        .hit
    );
    // The seed kernel gives the same answer away from edges.
    let a = records(
        &cast(&m, &["--kernel", "seed"], "0.1,0.2,5,0,0,-1\n")
            .success()
            .get_output()
            .stdout,
    );
    let b = records(
        &cast(&m, &[], "0.1,0.2,5,0,0,-1\n")
            .success()
            .get_output()
            .stdout,
    );
    assert_eq!(a[0].triangle, b[0].triangle);
    assert!((a[0].t.unwrap() - b[0].t.unwrap()).abs() < 1e-5);
}

#[test]
fn obj_faces_keep_their_polygon_id_and_materials_their_names() {
    // cornell_box: 8 objects of quads written with negative indices, two .mtl files.
    let m = fixture("obj/tobj/cornell_box.obj");
    let out = raypick()
        .args(["info", "--json"])
        .arg(&m)
        .assert()
        .success()
        .get_output()
        .stdout
        .clone();
    let info: serde_json::Value = serde_json::from_slice(&out).unwrap();
    assert_eq!(info["triangles"], 36);
    assert_eq!(info["meshes"], 8);
    // A ray straight down onto the floor (y = 0) near the centre.
    let r = records(
        &cast(&m, &["--query", "all"], "278,500,279,0,-1,0\n")
            .success()
            .get_output()
            .stdout,
    );
    let floor = r.last().unwrap();
    assert_eq!(floor.mesh_name.as_deref(), Some("floor"));
    assert!(
        floor.face.unwrap() <= 1,
        "a quad's two triangles share its face id"
    );
    assert_eq!(floor.material.as_deref(), Some("white"));
}

#[test]
fn regression_obj_faces_without_vt_or_vn_do_not_borrow_them() {
    // QA B6: tobj gives faces without vt/vn another vertex's indices.
    let dir = Scratch::new();
    let p = dir.file(
        "mixed.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0.1 0.2\nvt 0.3 0.4\nvt 0.5 0.6\nvn 0 1 0\n\
         f 1/1/1 2/2/1 3/3/1\nf 2 4 3\n",
    );
    let r = records(
        &cast(&p, &["-q"], "0.2,0.2,1,0,0,-1\n0.8,0.8,1,0,0,-1\n")
            .success()
            .get_output()
            .stdout,
    );
    assert!(r[0].texcoord_0.is_some());
    assert_eq!(
        r[0].normal,
        Some([0.0, 1.0, 0.0]),
        "the file's normal where the face has one"
    );
    assert_eq!(r[1].triangle, Some(1));
    assert_eq!(r[1].texcoord_0, None, "no borrowed texcoord");
    assert_eq!(
        r[1].normal,
        Some([0.0, 0.0, 1.0]),
        "the geometric normal where the face has none"
    );
}

#[test]
fn regression_json_output_stopped_by_a_bad_ray_is_still_an_array() {
    // QA M5: the array was left open.
    let dir = Scratch::new();
    let m = dir.sphere();
    let a = cast(
        &m,
        &["--format", "json", "--fields", "ray,hit"],
        "0,0,5,0,0,-1\n0,0,5,0,0,0\n",
    )
    .code(2);
    let v: serde_json::Value = serde_json::from_slice(&a.get_output().stdout).expect("valid JSON");
    assert_eq!(v, serde_json::json!([{"ray": 0, "hit": true}]));
}
