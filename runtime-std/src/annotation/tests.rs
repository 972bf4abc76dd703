use super::*;

fn parse(text: &str) -> Result<Annotations, AnnotationError> {
    from_toml_str(text, Path::new("cars.toml"))
}

fn err(text: &str) -> String {
    match parse(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

const GOOD: &str = r#"
[[vehicle]]
name = "car-1"
keys = [
  { frame = 12, window = [300, 40, 330, 62], mask = [[302,44],[328,44],[329,61],[301,61]] },
  { frame = 40, window = [280, 90, 330, 130] },
  { frame = 70, window = [230.5, 190, 320, 260.25] },
]

[[vehicle]]
name = "car-2"
keys = [
  { frame = 30, window = [10, 10, 20, 20] },
  { frame = 5, window = [10, 10, 20, 20] },
  { frame = 20, window = [10, 10, 20, 20] },
]
"#;

#[test]
fn reads_design_example() {
    let a = parse(GOOD).expect("valid");
    assert_eq!(a.vehicles.len(), 2);
    let v = &a.vehicles[0];
    assert_eq!(v.name, "car-1");
    assert_eq!(v.keys[0].frame, 12);
    assert_eq!(v.keys[0].window, [300.0, 40.0, 330.0, 62.0]);
    assert_eq!(v.keys[0].mask.as_ref().map(Vec::len), Some(4));
    assert_eq!(v.keys[1].mask, None);
    assert_eq!(v.keys[2].window, [230.5, 190.0, 320.0, 260.25]);
    // Keys come back sorted by frame.
    let frames: Vec<u32> = a.vehicles[1].keys.iter().map(|k| k.frame).collect();
    assert_eq!(frames, [5, 20, 30]);
}

#[test]
fn toml_round_trip() {
    let a = parse(GOOD).expect("valid");
    let b = parse(&a.to_toml_string()).expect("re-read");
    assert_eq!(a, b);
}

#[test]
fn too_few_keys() {
    let text = "[[vehicle]]\nname = \"car-1\"\nkeys = [{ frame = 1, window = [0,0,5,5] }]\n\n[[vehicle]]\nname = \"car-3\"\nkeys = [\n  { frame = 1, window = [0,0,5,5] },\n  { frame = 2, window = [0,0,5,5] },\n]\n";
    let e = parse(text).expect_err("too few");
    assert_eq!(e.fault(), Some(&Fault::TooFewKeys { count: 1 }));
    assert_eq!(
        e.to_string(),
        "cars.toml:2: vehicle \"car-1\": only 1 keys (need at least 3)"
    );
    let text2 = text.replacen("keys = [{ frame = 1, window = [0,0,5,5] }]", "keys = [{ frame = 1, window = [0,0,5,5] }, { frame = 2, window = [0,0,5,5] }, { frame = 3, window = [0,0,5,5] }]", 1);
    assert_eq!(
        err(&text2),
        "cars.toml:6: vehicle \"car-3\": only 2 keys (need at least 3)"
    );
}

#[test]
fn duplicate_frames() {
    let text = "[[vehicle]]\nname = \"car-1\"\nkeys = [\n  { frame = 1, window = [0,0,5,5] },\n  { frame = 2, window = [0,0,5,5] },\n  { frame = 1, window = [0,0,6,6] },\n]\n";
    let e = parse(text).expect_err("dup");
    assert_eq!(e.fault(), Some(&Fault::DuplicateFrame { frame: 1 }));
    assert!(e
        .to_string()
        .starts_with("cars.toml:6: vehicle \"car-1\": "));
}

#[test]
fn empty_windows() {
    for w in ["[5,0,5,5]", "[0,5,5,5]", "[6,0,5,5]", "[0,0,5,-1]"] {
        let text = format!("[[vehicle]]\nname = \"car-1\"\nkeys = [\n  {{ frame = 1, window = [0,0,5,5] }},\n  {{ frame = 2, window = {w} }},\n  {{ frame = 3, window = [0,0,6,6] }},\n]\n");
        let e = parse(&text).expect_err("empty");
        assert!(
            matches!(e.fault(), Some(Fault::EmptyWindow { frame: 2, .. })),
            "{e}"
        );
        assert!(e.to_string().starts_with("cars.toml:5: "), "{e}");
    }
}

#[test]
fn non_finite_window() {
    let text = "[[vehicle]]\nname = \"car-1\"\nkeys = [\n  { frame = 1, window = [0,0,nan,5] },\n  { frame = 2, window = [0,0,5,5] },\n  { frame = 3, window = [0,0,6,6] },\n]\n";
    let e = parse(text).expect_err("nan");
    assert_eq!(e.fault(), Some(&Fault::NotFinite { frame: 1 }));
}

#[test]
fn duplicate_and_empty_names() {
    let keys = "keys = [{ frame = 1, window = [0,0,5,5] }, { frame = 2, window = [0,0,5,5] }, { frame = 3, window = [0,0,5,5] }]\n";
    let text =
        format!("[[vehicle]]\nname = \"car-1\"\n{keys}[[vehicle]]\nname = \"car-1\"\n{keys}");
    assert_eq!(
        err(&text),
        "cars.toml:5: vehicle \"car-1\": name used twice (first at line 2)"
    );
    let text = format!("[[vehicle]]\nname = \"  \"\n{keys}");
    assert_eq!(err(&text), "cars.toml:2: vehicle \"  \": empty name");
}

#[test]
fn mask_faults() {
    let key = |mask: &str| {
        format!("[[vehicle]]\nname = \"car-1\"\nkeys = [\n  {{ frame = 1, window = [10,10,20,20], mask = {mask} }},\n  {{ frame = 2, window = [0,0,5,5] }},\n  {{ frame = 3, window = [0,0,6,6] }},\n]\n")
    };
    let e = parse(&key("[[10,10],[20,20]]")).expect_err("2 vertices");
    assert_eq!(
        e.fault(),
        Some(&Fault::MaskTooFewVertices { frame: 1, count: 2 })
    );
    assert_eq!(
        e.to_string(),
        "cars.toml:4: vehicle \"car-1\": key at frame 1: mask has 2 vertices (need at least 3)"
    );
    // 2 px outside is tolerated ...
    parse(&key("[[8,8],[22,10],[20,22]]")).expect("within 2 px");
    // ... 2.5 px is not.
    let e = parse(&key("[[10,10],[22.5,10],[20,20]]")).expect_err("outside");
    match e.fault() {
        Some(Fault::MaskOutsideWindow {
            frame: 1,
            vertex,
            distance,
            ..
        }) => {
            assert_eq!(*vertex, [22.5, 10.0]);
            assert!((distance - 2.5).abs() < 1e-9);
        }
        other => panic!("{other:?}"),
    }
    // A multi-line mask names the vertex's own line.
    let text = "[[vehicle]]\nname = \"car-1\"\nkeys = [\n  { frame = 1, window = [10,10,20,20], mask = [\n    [10,10],\n    [10,20],\n    [30,20],\n  ] },\n  { frame = 2, window = [0,0,5,5] },\n  { frame = 3, window = [0,0,6,6] },\n]\n";
    assert!(err(text).starts_with(
        "cars.toml:7: vehicle \"car-1\": key at frame 1: mask vertex [30, 20] lies 10.0 px outside"
    ));
}

#[test]
fn syntax_and_shape_errors_are_one_line() {
    for (text, line) in [
            ("[[vehicle]]\nname = \"car-1\"\nkeys = [ { frame = -1, window = [0,0,5,5] } ]\n", 3),
            ("[[vehicle]]\nname = \"car-1\"\nkeys = [ { frame = 1, window = [0,0,5] } ]\n", 3),
            ("[[vehicle]]\nname = \"car-1\"\nkeys = [ { frame = 1, window = [0,0,5,5], maks = [] } ]\n", 3),
            ("[[vehicle]]\nname = \"car-1\"\n\nkeys = [ { frame = 1, window = [0,0,5,5] }\n", 4),
        ] {
            let e = parse(text).expect_err("bad");
            let s = e.to_string();
            assert!(matches!(e, AnnotationError::Parse { .. }), "{s}");
            assert!(!s.contains('\n'), "{s}");
            assert!(s.starts_with(&format!("cars.toml:{line}: ")), "{s}");
        }
    assert_eq!(err("# nothing\n"), "cars.toml: no vehicles annotated");
}

#[test]
fn video_checks() {
    let text = "[[vehicle]]\nname = \"car-1\"\nkeys = [\n  { frame = 0, window = [-10,-10,1,1] },\n  { frame = 50, window = [310,200,330,250] },\n  { frame = 99, window = [0,0,6,6] },\n]\n";
    let a = parse(text).expect("valid");
    a.check_against_video(100, 320, 240)
        .expect("partly outside is fine");
    let e = a.check_against_video(99, 320, 240).expect_err("past end");
    assert_eq!(
        e.to_string(),
        "vehicle \"car-1\": key frame 99 is past the end of the video (99 frames, last is 98)"
    );
    let e = a.check_against_video(100, 310, 240).expect_err("outside");
    assert!(matches!(
        e.fault(),
        Some(Fault::WindowOutsideFrame { frame: 50, .. })
    ));
    let e = a.check_against_video(100, 320, 200).expect_err("outside");
    assert!(matches!(
        e.fault(),
        Some(Fault::WindowOutsideFrame { frame: 50, .. })
    ));
    let a2 = parse(&text.replace("[-10,-10,1,1]", "[-10,-10,0,5]")).expect("valid");
    assert!(a2.check_against_video(100, 320, 240).is_err());

    // Through a file, the error names file and line.
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("cars.toml");
    std::fs::write(&file, text).expect("write");
    let e = load_for_video(&file, 60, 320, 240).expect_err("past end");
    assert_eq!(
            e.to_string(),
            format!(
                "{}:6: vehicle \"car-1\": key frame 99 is past the end of the video (60 frames, last is 59)",
                file.display()
            )
        );
}

#[test]
fn load_dispatch() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("cars.toml");
    std::fs::write(&file, GOOD).expect("write");
    assert_eq!(load(&file).expect("toml").vehicles.len(), 2);
    let e = load(&dir.path().join("missing.toml")).expect_err("missing");
    assert!(matches!(e, AnnotationError::Io { .. }));
    let e = load(&dir.path().join("cars.txt")).expect_err("unknown");
    assert!(matches!(e, AnnotationError::UnknownFormat { .. }));
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).expect("mkdir");
    assert!(matches!(
        load(&empty).expect_err("empty"),
        AnnotationError::NoVehicles { .. }
    ));
}

fn labelme(shapes: &str, image: &str) -> String {
    format!(
        r#"{{
  "version": "5.0.1",
  "flags": {{}},
  "shapes": [{shapes}],
  "imagePath": "{image}",
  "imageData": null,
  "imageHeight": 240,
  "imageWidth": 320
}}"#
    )
}

fn rect(label: &str, p: [f64; 4]) -> String {
    format!(
        r#"
    {{
      "label": "{label}",
      "points": [[{}, {}], [{}, {}]],
      "group_id": null,
      "shape_type": "rectangle",
      "flags": {{}}
    }}"#,
        p[0], p[1], p[2], p[3]
    )
}

fn poly(label: &str, p: &[[f64; 2]]) -> String {
    let pts: Vec<String> = p.iter().map(|q| format!("[{}, {}]", q[0], q[1])).collect();
    format!(
        r#"
    {{
      "label": "{label}",
      "points": [{}],
      "group_id": null,
      "shape_type": "polygon",
      "flags": {{}}
    }}"#,
        pts.join(", ")
    )
}

#[test]
fn labelme_import() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let m1 = [[101.0, 21.0], [118.0, 21.0], [119.0, 38.0], [100.0, 38.0]];
    // Frame 12: car-1 rectangle (corners swapped) + polygon, car-2 polygon only.
    std::fs::write(
        d.join("frame_0012.json"),
        labelme(
            &[
                rect("car-1", [120.0, 40.0, 100.0, 20.0]),
                poly("car-1", &m1),
                poly("car-2", &[[5.0, 5.0], [15.0, 6.0], [10.0, 14.5]]),
            ]
            .join(","),
            "frame_0012.png",
        ),
    )
    .expect("write");
    // No digits in the file name: the frame comes from imagePath.
    std::fs::write(
        d.join("later.json"),
        labelme(
            &[
                rect("car-1", [90.0, 50.0, 115.0, 75.5]),
                rect("car-2", [4.0, 4.0, 17.0, 16.0]),
            ]
            .join(","),
            "../frames/0040.png",
        ),
    )
    .expect("write");
    std::fs::write(
        d.join("0070.json"),
        labelme(
            &[
                rect("car-2", [3.0, 3.0, 18.0, 17.0]),
                rect("car-1", [80.0, 90.0, 112.0, 120.0]),
            ]
            .join(","),
            "0070.png",
        ),
    )
    .expect("write");
    std::fs::write(d.join("0100.json"), labelme("", "0100.png")).expect("write");
    std::fs::write(d.join("notes.txt"), "ignored").expect("write");

    let a = load(d).expect("labelme dir");
    let expected = Annotations {
        road: RoadHints::default(),
        vehicles: vec![
            VehicleAnnotation {
                name: "car-1".into(),
                keys: vec![
                    Key {
                        frame: 12,
                        window: [100.0, 20.0, 120.0, 40.0],
                        mask: Some(m1.to_vec()),
                    },
                    Key {
                        frame: 40,
                        window: [90.0, 50.0, 115.0, 75.5],
                        mask: None,
                    },
                    Key {
                        frame: 70,
                        window: [80.0, 90.0, 112.0, 120.0],
                        mask: None,
                    },
                ],
            },
            VehicleAnnotation {
                name: "car-2".into(),
                keys: vec![
                    Key {
                        frame: 12,
                        window: [5.0, 5.0, 15.0, 14.5],
                        mask: Some(vec![[5.0, 5.0], [15.0, 6.0], [10.0, 14.5]]),
                    },
                    Key {
                        frame: 40,
                        window: [4.0, 4.0, 17.0, 16.0],
                        mask: None,
                    },
                    Key {
                        frame: 70,
                        window: [3.0, 3.0, 18.0, 17.0],
                        mask: None,
                    },
                ],
            },
        ],
    };
    assert_eq!(a, expected);

    // The same through TOML, and back out to LabelMe and in again.
    assert_eq!(
        from_toml_str(&a.to_toml_string(), Path::new("x.toml")).expect("toml"),
        a
    );
    let out = d.join("export");
    a.write_labelme(&out, 320, 240).expect("export");
    assert_eq!(load(&out).expect("re-import"), a);

    // A single file is too few keys; the error names the vehicle.
    let e = load(&d.join("0070.json")).expect_err("one frame");
    assert!(matches!(e.fault(), Some(Fault::TooFewKeys { count: 1 })));
    // An explicit list.
    let list = [
        d.join("0070.json"),
        d.join("later.json"),
        d.join("frame_0012.json"),
    ];
    assert_eq!(load_labelme(&list).expect("list"), a);
}

#[test]
fn labelme_errors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let f = d.join("0001.json");
    std::fs::write(
        &f,
        labelme(&poly("car-1", &[[1.0, 1.0], [2.0, 2.0]]), "0001.png"),
    )
    .expect("write");
    std::fs::write(
        d.join("0002.json"),
        labelme(&rect("car-1", [0.0, 0.0, 4.0, 4.0]), "0002.png"),
    )
    .expect("write");
    std::fs::write(
        d.join("0003.json"),
        labelme(&rect("car-1", [0.0, 0.0, 4.0, 4.0]), "0003.png"),
    )
    .expect("write");
    let e = load(d).expect_err("2-vertex mask");
    assert_eq!(
        e.to_string(),
        format!(
            "{}:6: vehicle \"car-1\": key at frame 1: mask has 2 vertices (need at least 3)",
            f.display()
        )
    );
    std::fs::write(
        &f,
        labelme(&rect("car-1", [0.0, 0.0, 0.0, 4.0]), "0001.png"),
    )
    .expect("write");
    assert!(matches!(
        load(d).expect_err("empty").fault(),
        Some(Fault::EmptyWindow { frame: 1, .. })
    ));
    std::fs::write(
        &f,
        labelme(&rect("car-1", [0.0, 0.0, 4.0, 4.0]), "0001.png").replace("rectangle", "circle"),
    )
    .expect("write");
    let s = load(d).expect_err("circle").to_string();
    assert!(s.contains("\"circle\" is not supported"), "{s}");
    std::fs::write(d.join("x0001.json"), labelme("", "")).expect("write");
    let s = load(d).expect_err("same frame").to_string();
    assert!(s.contains("frame 1 is also annotated in"), "{s}");
    std::fs::write(d.join("x0001.json"), "{ \"shapes\": [ oops ] }").expect("write");
    let e = load(d).expect_err("bad json");
    assert!(matches!(
        e,
        AnnotationError::Parse {
            at: Location { line: Some(1), .. },
            ..
        }
    ));
    let nodigits = d.join("sub");
    std::fs::create_dir(&nodigits).expect("mkdir");
    std::fs::write(nodigits.join("frame.json"), labelme("", "img.png")).expect("write");
    let s = load(&nodigits).expect_err("no digits").to_string();
    assert!(
        s.ends_with("no frame number in the file name or its imagePath"),
        "{s}"
    );
}

#[test]
fn fixtures_load() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/annotations");
    for (file, at_least, frames) in [
        ("cdnet-highway.toml", 6, 1699),
        ("uk-motorway-cctv.toml", 4, 750),
    ] {
        let path = root.join(file);
        let a = match load_for_video(&path, frames, 320, 240) {
            Ok(a) => a,
            Err(e) => panic!("{e}"),
        };
        assert!(a.vehicles.len() >= at_least, "{file}: {}", a.vehicles.len());
        for v in &a.vehicles {
            assert!((3..=5).contains(&v.keys.len()), "{file}: {}", v.name);
            for k in &v.keys {
                let m = k.mask.as_ref().map_or(0, Vec::len);
                assert!(
                    (6..=12).contains(&m),
                    "{file}: {} frame {}",
                    v.name,
                    k.frame
                );
                // Fully visible keys.
                let w = k.window;
                assert!(w[0] >= 0.0 && w[1] >= 0.0 && w[2] <= 320.0 && w[3] <= 240.0);
            }
        }
    }
}
