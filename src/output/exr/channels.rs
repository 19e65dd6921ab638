//! The render passes: the channels a render can write (each a view of a
//! [`PixelSample`]), their names in both layouts, and `--channels` selection.
//!
//! | raypick | blender layout | type | miss |
//! |---|---|---|---|
//! | `Z` | `ViewLayer.Depth.Z` | float | +inf |
//! | `range` | `ViewLayer.Range.X` | float | +inf |
//! | `P.X P.Y P.Z` | `ViewLayer.Position.X/Y/Z` | float | 0 |
//! | `N.X N.Y N.Z` | `ViewLayer.Normal.X/Y/Z` | float | 0 |
//! | `Ng.X Ng.Y Ng.Z` | `ViewLayer.GeometricNormal.X/Y/Z` | float | 0 |
//! | `uv.U uv.V` | `ViewLayer.UV.U/V` | float | 0 |
//! | `bary.U bary.V` | `ViewLayer.Barycentric.U/V` | float | 0 |
//! | `triangle` | `ViewLayer.IndexTriangle.X` | uint32 | 4294967295 |
//! | `mesh` | `ViewLayer.IndexOB.X` | uint32 | 4294967295 |
//! | `instance` | `ViewLayer.IndexInstance.X` | uint32 | 4294967295 |
//! | `facing` | `ViewLayer.Facing.X` | float | 0 (1 front, -1 back) |
//! | `A` | `ViewLayer.Combined.A` | float | 0 (1 on a hit) |
//!
//! Blender splits a multilayer channel name from the right into view layer, pass
//! and channel; its own passes keep Blender's names (Depth, Position, Normal, UV,
//! IndexOB for the object index, the Combined pass's alpha), the others are named
//! the way Blender names custom passes. `--channels` takes any of these names, a
//! group (`P`, `N`, `Ng`, `uv`, `bary`, or the name of a one-channel pass), or
//! `all`.

pub use crate::output::pixel::PixelSample;

/// One channel of the EXR.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    Z,
    Range,
    PX,
    PY,
    PZ,
    NX,
    NY,
    NZ,
    NgX,
    NgY,
    NgZ,
    UvU,
    UvV,
    BaryU,
    BaryV,
    Triangle,
    Mesh,
    Instance,
    Facing,
    A,
}

/// `--layout raypick|blender`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    Raypick,
    Blender,
}

/// A channel's value at one pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Float(f32),
    Id(u32),
}

/// (channel, raypick name, blender name, group).
const TABLE: [(Channel, &str, &str, &str); 20] = [
    (Channel::Z, "Z", "ViewLayer.Depth.Z", "Z"),
    (Channel::Range, "range", "ViewLayer.Range.X", "range"),
    (Channel::PX, "P.X", "ViewLayer.Position.X", "P"),
    (Channel::PY, "P.Y", "ViewLayer.Position.Y", "P"),
    (Channel::PZ, "P.Z", "ViewLayer.Position.Z", "P"),
    (Channel::NX, "N.X", "ViewLayer.Normal.X", "N"),
    (Channel::NY, "N.Y", "ViewLayer.Normal.Y", "N"),
    (Channel::NZ, "N.Z", "ViewLayer.Normal.Z", "N"),
    (Channel::NgX, "Ng.X", "ViewLayer.GeometricNormal.X", "Ng"),
    (Channel::NgY, "Ng.Y", "ViewLayer.GeometricNormal.Y", "Ng"),
    (Channel::NgZ, "Ng.Z", "ViewLayer.GeometricNormal.Z", "Ng"),
    (Channel::UvU, "uv.U", "ViewLayer.UV.U", "uv"),
    (Channel::UvV, "uv.V", "ViewLayer.UV.V", "uv"),
    (Channel::BaryU, "bary.U", "ViewLayer.Barycentric.U", "bary"),
    (Channel::BaryV, "bary.V", "ViewLayer.Barycentric.V", "bary"),
    (
        Channel::Triangle,
        "triangle",
        "ViewLayer.IndexTriangle.X",
        "triangle",
    ),
    (Channel::Mesh, "mesh", "ViewLayer.IndexOB.X", "mesh"),
    (
        Channel::Instance,
        "instance",
        "ViewLayer.IndexInstance.X",
        "instance",
    ),
    (Channel::Facing, "facing", "ViewLayer.Facing.X", "facing"),
    (Channel::A, "A", "ViewLayer.Combined.A", "A"),
];

/// Every channel, in table order.
pub fn all() -> Vec<Channel> {
    TABLE.iter().map(|row| row.0).collect()
}

impl Channel {
    fn row(self) -> &'static (Channel, &'static str, &'static str, &'static str) {
        TABLE
            .iter()
            .find(|row| row.0 == self)
            .expect("every channel is in TABLE")
    }

    /// The channel's name in `layout`.
    pub fn name(self, layout: Layout) -> &'static str {
        match layout {
            Layout::Raypick => self.row().1,
            Layout::Blender => self.row().2,
        }
    }

    /// Ids are uint32; everything else is float (half with `--half`).
    pub fn is_id(self) -> bool {
        matches!(self, Channel::Triangle | Channel::Mesh | Channel::Instance)
    }

    /// This channel's value in `s`.
    pub fn value(self, s: &PixelSample) -> Value {
        use Channel::*;
        let f = match self {
            Triangle => return Value::Id(s.triangle),
            Mesh => return Value::Id(s.mesh),
            Instance => return Value::Id(s.instance),
            Z => s.z,
            Range => s.range,
            PX => s.position[0],
            PY => s.position[1],
            PZ => s.position[2],
            NX => s.normal[0],
            NY => s.normal[1],
            NZ => s.normal[2],
            NgX => s.geometric_normal[0],
            NgY => s.geometric_normal[1],
            NgZ => s.geometric_normal[2],
            UvU => s.uv[0],
            UvV => s.uv[1],
            BaryU => s.bary[0],
            BaryV => s.bary[1],
            Facing => s.facing,
            A => s.hit as u8 as f32,
        };
        Value::Float(f)
    }
}

/// `--channels`: names, groups or `all`, in table order without repeats.
pub fn select(list: Option<&[String]>) -> Result<Vec<Channel>, String> {
    let Some(list) = list else {
        return Ok(all());
    };
    let mut chosen = Vec::new();
    for raw in list {
        let name = raw.trim();
        let matched: Vec<Channel> = TABLE
            .iter()
            .filter(|(_, n, b, g)| name == "all" || name == *n || name == *b || name == *g)
            .map(|row| row.0)
            .collect();
        if matched.is_empty() {
            let groups: Vec<&str> = TABLE.iter().map(|r| r.3).collect::<Vec<_>>();
            let mut groups = groups;
            groups.dedup();
            return Err(format!(
                "--channels: unknown channel {name:?} (channels: {}; groups: {}; or all)",
                TABLE.iter().map(|r| r.1).collect::<Vec<_>>().join(","),
                groups.join(",")
            ));
        }
        chosen.extend(matched);
    }
    Ok(all().into_iter().filter(|c| chosen.contains(c)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_and_names_select_channels() {
        let s = |l: &[&str]| select(Some(&l.iter().map(|x| x.to_string()).collect::<Vec<_>>()));
        assert_eq!(
            s(&["P"]).unwrap(),
            vec![Channel::PX, Channel::PY, Channel::PZ]
        );
        assert_eq!(
            s(&["A", "Z", "N.Y"]).unwrap(),
            vec![Channel::Z, Channel::NY, Channel::A]
        );
        assert_eq!(s(&["ViewLayer.Depth.Z", "Z"]).unwrap(), vec![Channel::Z]);
        assert_eq!(s(&["all"]).unwrap().len(), 20);
        assert_eq!(select(None).unwrap().len(), 20);
        let e = s(&["Q"]).unwrap_err();
        assert!(e.starts_with("--channels: unknown channel \"Q\""), "{e}");
    }

    #[test]
    fn names_are_unique_in_both_layouts() {
        for layout in [Layout::Raypick, Layout::Blender] {
            let mut names: Vec<&str> = all().iter().map(|c| c.name(layout)).collect();
            names.sort();
            names.dedup();
            assert_eq!(names.len(), 20);
        }
    }

    #[test]
    fn misses_have_the_documented_values() {
        let m = PixelSample::MISS;
        assert_eq!(Channel::Z.value(&m), Value::Float(f32::INFINITY));
        assert_eq!(Channel::Range.value(&m), Value::Float(f32::INFINITY));
        assert_eq!(Channel::Triangle.value(&m), Value::Id(u32::MAX));
        assert_eq!(Channel::A.value(&m), Value::Float(0.0));
        assert_eq!(Channel::Facing.value(&m), Value::Float(0.0));
    }
}
