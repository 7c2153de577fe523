//! The general families in device files: a spatial point mass (`point-mass`, 4 to 12
//! cables), a planar rigid body (`planar-body`, 4 to 12 cables) and a spatial rigid body
//! (`spatial-body`, 7 to 12 cables), each with optional swivelling pulleys.
//!
//! The core types are const generic in the cable count; [`General`] holds one of them with
//! the count read from the file, and [`with_general!`](crate::with_general) runs code
//! generic over `(N, M)` on whichever it holds.

use cdpr_core::DesignError;
use cdpr_core::nalgebra::{Vector2, Vector3};
use cdpr_core::planar_body::PlanarBody;
use cdpr_core::point_mass::PointMass;
use cdpr_core::pose::Convention;
use cdpr_core::pulley::Anchor;
use cdpr_core::spatial_body::SpatialBody;

/// A model of one of the general families, with its cable count.
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(missing_docs)]
pub enum General {
    Point4(PointMass<4>),
    Point5(PointMass<5>),
    Point6(PointMass<6>),
    Point7(PointMass<7>),
    Point8(PointMass<8>),
    Point9(PointMass<9>),
    Point10(PointMass<10>),
    Point11(PointMass<11>),
    Point12(PointMass<12>),
    Planar4(PlanarBody<4>),
    Planar5(PlanarBody<5>),
    Planar6(PlanarBody<6>),
    Planar7(PlanarBody<7>),
    Planar8(PlanarBody<8>),
    Planar9(PlanarBody<9>),
    Planar10(PlanarBody<10>),
    Planar11(PlanarBody<11>),
    Planar12(PlanarBody<12>),
    Spatial7(SpatialBody<7>),
    Spatial8(SpatialBody<8>),
    Spatial9(SpatialBody<9>),
    Spatial10(SpatialBody<10>),
    Spatial11(SpatialBody<11>),
    Spatial12(SpatialBody<12>),
}

/// Runs `$body` with `$r` bound to the core model a [`General`] holds (a
/// `&PointMass<M>`, `&PlanarBody<M>` or `&SpatialBody<M>`, each a `CableRobot<N, M>`).
///
/// ```
/// use cdpr_core::CableRobot;
/// use cdpr_device::device::{Device, Model};
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../devices/suspended-8.toml");
/// let d = Device::load(path)?;
/// let Model::General(g) = &d.model else { unreachable!() };
/// let lengths = cdpr_device::with_general!(g, r => {
///     let q = cdpr_core::nalgebra::SVector::from_iterator(d.workspace.centre());
///     r.kinematics(&q)?.lengths.len()
/// });
/// assert_eq!(lengths, 8);
/// # Ok(())
/// # }
/// ```
#[macro_export]
macro_rules! with_general {
    ($g:expr, $r:ident => $body:expr) => {
        match $g {
            $crate::device::General::Point4($r) => $body,
            $crate::device::General::Point5($r) => $body,
            $crate::device::General::Point6($r) => $body,
            $crate::device::General::Point7($r) => $body,
            $crate::device::General::Point8($r) => $body,
            $crate::device::General::Point9($r) => $body,
            $crate::device::General::Point10($r) => $body,
            $crate::device::General::Point11($r) => $body,
            $crate::device::General::Point12($r) => $body,
            $crate::device::General::Planar4($r) => $body,
            $crate::device::General::Planar5($r) => $body,
            $crate::device::General::Planar6($r) => $body,
            $crate::device::General::Planar7($r) => $body,
            $crate::device::General::Planar8($r) => $body,
            $crate::device::General::Planar9($r) => $body,
            $crate::device::General::Planar10($r) => $body,
            $crate::device::General::Planar11($r) => $body,
            $crate::device::General::Planar12($r) => $body,
            $crate::device::General::Spatial7($r) => $body,
            $crate::device::General::Spatial8($r) => $body,
            $crate::device::General::Spatial9($r) => $body,
            $crate::device::General::Spatial10($r) => $body,
            $crate::device::General::Spatial11($r) => $body,
            $crate::device::General::Spatial12($r) => $body,
        }
    };
}

/// Which general family.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Family {
    /// Spatial point mass (x, y, z).
    PointMass,
    /// Planar rigid body (x, y, φ).
    PlanarBody,
    /// Spatial rigid body (x, y, z and three angles).
    SpatialBody,
}

impl Family {
    /// The name in device files.
    pub fn name(self) -> &'static str {
        match self {
            Family::PointMass => "point-mass",
            Family::PlanarBody => "planar-body",
            Family::SpatialBody => "spatial-body",
        }
    }

    /// The family with this [`Family::name`].
    pub fn from_name(name: &str) -> Option<Self> {
        [Family::PointMass, Family::PlanarBody, Family::SpatialBody]
            .into_iter()
            .find(|f| f.name() == name)
    }

    /// Fewest and most cables.
    pub fn cable_range(self) -> (usize, usize) {
        match self {
            Family::PointMass | Family::PlanarBody => (4, 12),
            Family::SpatialBody => (cdpr_core::spatial_body::MIN_CABLES, 12),
        }
    }
}

/// What the validator read, in SI, before the cable count is fixed.
pub(crate) struct GeneralParts {
    pub(crate) family: Family,
    /// Per cable, the anchor (planar body: z = 0) and its optional pulley.
    pub(crate) anchors: Vec<Anchor>,
    /// Per cable, the attachment in the body frame (planar body: z = 0; point mass: none).
    pub(crate) attachments: Vec<Vector3<f64>>,
    pub(crate) mass: f64,
    pub(crate) com: Vector3<f64>,
    pub(crate) gravity: Vector3<f64>,
    pub(crate) convention: Convention,
}

fn arr<T: Copy, const M: usize>(v: &[T]) -> Option<[T; M]> {
    <[T; M]>::try_from(v).ok()
}

/// The spatial body's model for `$m` cables, or `Err(COUNT)` below its fewest.
macro_rules! spatial {
    ($p:expr, $a:expr, $b:expr) => {
        return Err(COUNT)
    };
    ($p:expr, $a:expr, $b:expr, $spatial:ident) => {
        General::$spatial(SpatialBody::new(
            $a,
            $b,
            $p.mass,
            $p.com,
            $p.gravity,
            $p.convention,
        )?)
    };
}

macro_rules! build {
    ($p:expr, $m:literal, $point:ident, $planar:ident $(, $spatial:ident)?) => {{
        let p = $p;
        let a: [Anchor; $m] = arr(&p.anchors).ok_or(COUNT)?;
        let b: [Vector3<f64>; $m] = arr(&p.attachments).ok_or(COUNT)?;
        match p.family {
            Family::PointMass => General::$point(PointMass::new(a, p.mass, p.gravity)?),
            Family::PlanarBody => General::$planar(PlanarBody::new(
                a,
                b.map(|v| Vector2::new(v.x, v.y)),
                p.mass,
                Vector2::new(p.com.x, p.com.y),
                Vector2::new(p.gravity.x, p.gravity.y),
            )?),
            Family::SpatialBody => spatial!(p, a, b $(, $spatial)?),
        }
    }};
}

const COUNT: DesignError = DesignError::Degenerate {
    what: "the cable count is outside the family's range",
};

impl General {
    /// Builds the model; the cable count is the length of `p.anchors`.
    pub(crate) fn build(p: &GeneralParts) -> Result<Self, DesignError> {
        let (lo, hi) = p.family.cable_range();
        let m = p.anchors.len();
        if m < lo || m > hi || p.attachments.len() != m {
            return Err(COUNT);
        }
        Ok(match m {
            4 => build!(p, 4, Point4, Planar4),
            5 => build!(p, 5, Point5, Planar5),
            6 => build!(p, 6, Point6, Planar6),
            7 => build!(p, 7, Point7, Planar7, Spatial7),
            8 => build!(p, 8, Point8, Planar8, Spatial8),
            9 => build!(p, 9, Point9, Planar9, Spatial9),
            10 => build!(p, 10, Point10, Planar10, Spatial10),
            11 => build!(p, 11, Point11, Planar11, Spatial11),
            12 => build!(p, 12, Point12, Planar12, Spatial12),
            _ => return Err(COUNT),
        })
    }

    /// The family.
    pub fn family(&self) -> Family {
        use General::*;
        match self {
            Point4(_) | Point5(_) | Point6(_) | Point7(_) | Point8(_) | Point9(_) | Point10(_)
            | Point11(_) | Point12(_) => Family::PointMass,
            Planar4(_) | Planar5(_) | Planar6(_) | Planar7(_) | Planar8(_) | Planar9(_)
            | Planar10(_) | Planar11(_) | Planar12(_) => Family::PlanarBody,
            Spatial7(_) | Spatial8(_) | Spatial9(_) | Spatial10(_) | Spatial11(_)
            | Spatial12(_) => Family::SpatialBody,
        }
    }

    /// Number of cables.
    pub fn cables(&self) -> usize {
        crate::with_general!(self, r => r.anchors().len())
    }

    /// The cable anchors (world frame, m) with their pulleys.
    pub fn anchors(&self) -> Vec<Anchor> {
        crate::with_general!(self, r => r.anchors().to_vec())
    }

    /// The attachments in the body frame (m; the point mass: all at its origin).
    pub fn attachments(&self) -> Vec<Vector3<f64>> {
        use General::*;
        match self {
            Planar4(_) | Planar5(_) | Planar6(_) | Planar7(_) | Planar8(_) | Planar9(_)
            | Planar10(_) | Planar11(_) | Planar12(_) => {
                planar_attachments(self).unwrap_or_default()
            }
            Spatial7(r) => r.attachments().to_vec(),
            Spatial8(r) => r.attachments().to_vec(),
            Spatial9(r) => r.attachments().to_vec(),
            Spatial10(r) => r.attachments().to_vec(),
            Spatial11(r) => r.attachments().to_vec(),
            Spatial12(r) => r.attachments().to_vec(),
            _ => vec![Vector3::zeros(); self.cables()],
        }
    }

    /// Moving mass (kg).
    pub fn mass(&self) -> f64 {
        crate::with_general!(self, r => r.mass())
    }

    /// Gravitational acceleration (m/s², world frame; the planar body: in-plane, z = 0).
    pub fn gravity(&self) -> Vector3<f64> {
        use General::*;
        let g2 = |g: Vector2<f64>| Vector3::new(g.x, g.y, 0.0);
        match self {
            Point4(r) => r.gravity(),
            Point5(r) => r.gravity(),
            Point6(r) => r.gravity(),
            Point7(r) => r.gravity(),
            Point8(r) => r.gravity(),
            Point9(r) => r.gravity(),
            Point10(r) => r.gravity(),
            Point11(r) => r.gravity(),
            Point12(r) => r.gravity(),
            Planar4(r) => g2(r.gravity()),
            Planar5(r) => g2(r.gravity()),
            Planar6(r) => g2(r.gravity()),
            Planar7(r) => g2(r.gravity()),
            Planar8(r) => g2(r.gravity()),
            Planar9(r) => g2(r.gravity()),
            Planar10(r) => g2(r.gravity()),
            Planar11(r) => g2(r.gravity()),
            Planar12(r) => g2(r.gravity()),
            Spatial7(r) => r.gravity(),
            Spatial8(r) => r.gravity(),
            Spatial9(r) => r.gravity(),
            Spatial10(r) => r.gravity(),
            Spatial11(r) => r.gravity(),
            Spatial12(r) => r.gravity(),
        }
    }

    /// Centre of mass in the body frame (m; the point mass: its origin).
    pub fn com(&self) -> Vector3<f64> {
        use General::*;
        let c2 = |c: Vector2<f64>| Vector3::new(c.x, c.y, 0.0);
        match self {
            Planar4(r) => c2(r.com()),
            Planar5(r) => c2(r.com()),
            Planar6(r) => c2(r.com()),
            Planar7(r) => c2(r.com()),
            Planar8(r) => c2(r.com()),
            Planar9(r) => c2(r.com()),
            Planar10(r) => c2(r.com()),
            Planar11(r) => c2(r.com()),
            Planar12(r) => c2(r.com()),
            Spatial7(r) => r.com(),
            Spatial8(r) => r.com(),
            Spatial9(r) => r.com(),
            Spatial10(r) => r.com(),
            Spatial11(r) => r.com(),
            Spatial12(r) => r.com(),
            _ => Vector3::zeros(),
        }
    }

    /// The orientation convention of a spatial rigid body (`None` for the other families).
    pub fn convention(&self) -> Option<Convention> {
        use General::*;
        match self {
            Spatial7(r) => Some(r.convention()),
            Spatial8(r) => Some(r.convention()),
            Spatial9(r) => Some(r.convention()),
            Spatial10(r) => Some(r.convention()),
            Spatial11(r) => Some(r.convention()),
            Spatial12(r) => Some(r.convention()),
            _ => None,
        }
    }
}

fn planar_attachments(g: &General) -> Option<Vec<Vector3<f64>>> {
    use General::*;
    let v3 = |b: &[Vector2<f64>]| b.iter().map(|b| Vector3::new(b.x, b.y, 0.0)).collect();
    Some(match g {
        Planar4(r) => v3(r.attachments()),
        Planar5(r) => v3(r.attachments()),
        Planar6(r) => v3(r.attachments()),
        Planar7(r) => v3(r.attachments()),
        Planar8(r) => v3(r.attachments()),
        Planar9(r) => v3(r.attachments()),
        Planar10(r) => v3(r.attachments()),
        Planar11(r) => v3(r.attachments()),
        Planar12(r) => v3(r.attachments()),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use std::path::Path;

    use crate::device::{Device, Model};

    const COMMON: &str = r#"
[tension]
f_min_n = 1.0
f_max_n = 50.0

[winch]
motor = "test"
rated_torque_nm = 1.0
drum_radius_m = 0.01
encoder_ppr = 4000
inertia_kgm2 = 1.0e-4
current_loop_tau_s = 0.001

[cable]
material = "nylon"
diameter_m = 0.001
axial_stiffness_n = 2400.0
damping_ratio = 0.05
"#;

    fn point_mass() -> String {
        format!(
            r#"family = "point-mass"
name = "pm"

[geometry]
mass_kg = 1.0
gravity_m_s2 = [0.0, 0.0, -9.81]
cables = [
  {{ a_m = [-1.0, -1.0, 2.0] }},
  {{ a_m = [1.0, -1.0, 2.0] }},
  {{ a_m = [1.0, 1.0, 2.0] }},
  {{ a_m = [-1.0, 1.0, 2.0], pulley = {{ radius_m = 0.02, axis = [0.0, 0.0, -1.0] }} }},
]
{COMMON}
[workspace]
x_m = [-0.3, 0.3]
y_m = [-0.3, 0.3]
z_m = [0.2, 1.0]
"#
        )
    }

    fn spatial() -> String {
        let mut cables = String::new();
        for i in 0..8 {
            let (sx, sy) = ([-1.0, 1.0, 1.0, -1.0][i % 4], [-1.0, -1.0, 1.0, 1.0][i % 4]);
            let (az, bz) = if i < 4 { (0.0, 0.1) } else { (3.0, -0.1) };
            cables.push_str(&format!(
                "  {{ a_m = [{:.1}, {:.1}, {az:.1}], b_m = [{:.1}, {:.1}, {bz:.1}] }},\n",
                2.0 * sx,
                2.0 * sy,
                0.2 * sx,
                0.2 * sy
            ));
        }
        format!(
            r#"family = "spatial-body"
name = "sb"

[geometry]
mass_kg = 10.0
com_m = [0.0, 0.0, 0.0]
gravity_m_s2 = [0.0, 0.0, -9.81]
convention = "euler-xyz"
cables = [
{cables}]
{COMMON}
[workspace]
x_m = [-0.5, 0.5]
y_m = [-0.5, 0.5]
z_m = [1.0, 2.0]
rx_deg = [-10.0, 10.0]
ry_deg = [-10.0, 10.0]
rz_deg = [-10.0, 10.0]
"#
        )
    }

    fn parse(text: &str) -> Result<Device, crate::FileError> {
        Device::parse(text, Path::new("dev/test.toml"))
    }

    /// One edit of a good text must fail with a message naming the file and every needle.
    fn fails(text: &str, from: &str, to: &str, needles: &[&str]) {
        assert!(text.contains(from), "the text lacks {from:?}");
        let bad = text.replacen(from, to, 1);
        let msg = parse(&bad).expect_err("accepted").to_string();
        assert!(msg.starts_with("dev/test.toml"), "{msg}");
        for n in needles {
            assert!(msg.contains(n), "{msg:?} lacks {n:?}");
        }
    }

    #[test]
    fn good_files_parse() {
        let d = parse(&point_mass()).unwrap();
        assert_eq!(d.model.family(), "point-mass");
        assert_eq!((d.model.dof(), d.model.cables()), (3, 4));
        let Model::General(g) = &d.model else {
            panic!("not general")
        };
        assert!(g.anchors()[3].pulley.is_some());
        let d = parse(&spatial()).unwrap();
        assert_eq!((d.model.dof(), d.model.cables()), (6, 8));
        let g = d.model.general().unwrap();
        assert_eq!(g.convention(), Some(cdpr_core::pose::Convention::EulerXyz));
        // The pose syntax: m and degrees, keys with units.
        let q = d.model.parse_pose("0.1,0,1.5,10,0,0").unwrap();
        assert!((q[3] - 10f64.to_radians()).abs() < 1e-15);
        let q2 = d
            .model
            .parse_pose("x_m=0.1,y_m=0,z_m=1.5,rx_deg=10,ry_deg=0,rz_deg=0")
            .unwrap();
        assert_eq!(q, q2);
        let k = d.model.kinematics(&q).unwrap();
        let fk = d
            .model
            .forward_kinematics(&k.lengths, &d.workspace.centre(), &Default::default())
            .unwrap();
        assert!(fk.converged, "{fk:?}");
        for (a, b) in fk.pose.iter().zip(&q) {
            assert!((a - b).abs() < 1e-6, "{fk:?} vs {q:?}");
        }
    }

    #[test]
    fn range_errors_name_field_value_and_range() {
        let pm = point_mass();
        fails(
            &pm,
            "mass_kg = 1.0",
            "mass_kg = -1.0",
            &["geometry.mass_kg", "-1", "[0, 10000] kg"],
        );
        fails(
            &pm,
            "[-1.0, -1.0, 2.0]",
            "[-1.0, -1.0, 200.0]",
            &["geometry.cables[0].a_m[2]", "200", "[-100, 100] m"],
        );
        fails(
            &pm,
            "[-1.0, -1.0, 2.0]",
            "[-1.0, -1.0]",
            &["geometry.cables[0].a_m", "exactly 3 numbers"],
        );
        fails(
            &pm,
            "radius_m = 0.02",
            "radius_m = 20.0",
            &["geometry.cables[3].pulley.radius_m", "20", "[0, 10] m"],
        );
        fails(
            &pm,
            "axis = [0.0, 0.0, -1.0]",
            "axis = [0.0, 0.0, 0.0]",
            &["geometry.cables[3].pulley.axis", "non-zero"],
        );
        fails(
            &pm,
            "gravity_m_s2 = [0.0, 0.0, -9.81]",
            "gravity_m_s2 = [0.0, 0.0, -981.0]",
            &["geometry.gravity_m_s2[2]", "-981", "[-100, 100] m/s²"],
        );
        fails(
            &pm,
            "z_m = [0.2, 1.0]",
            "z_m = [1.0, 0.2]",
            &["workspace.z_m", "lo < hi"],
        );
        fails(
            &pm,
            "z_m = [0.2, 1.0]",
            "",
            &["workspace.z_m is missing", "x_m, y_m, z_m"],
        );
        fails(
            &pm,
            "z_m = [0.2, 1.0]",
            "z_m = [0.2, 1.0]\nrx_deg = [-1.0, 1.0]",
            &["workspace.rx_deg is not a coordinate of a point-mass"],
        );
        fails(
            &pm,
            "a_m = [-1.0, 1.0, 2.0]",
            "a_m = [-1.0, 1.0, 2.0], b_m = [0.0, 0.0, 0.0]",
            &["geometry.cables[3].b_m is only for rigid bodies"],
        );
        fails(
            &pm,
            "mass_kg = 1.0",
            "mass_kg = 1.0\ncom_m = [0.0, 0.0, 0.0]",
            &["geometry.com_m is only for rigid bodies"],
        );
        fails(
            &pm,
            "mass_kg = 1.0",
            "mass_kg = 1.0\nconvention = \"euler-xyz\"",
            &["geometry.convention is only for a spatial-body"],
        );
        fails(
            &pm,
            "family = \"point-mass\"",
            "family = \"point-masses\"",
            &["field `family`", "\"point-masses\"", "\"spatial-body\""],
        );
        fails(
            &pm,
            "[tension]",
            "[control]\nobjective = \"min-norm\"\n\n[tension]",
            &["[control] is not used for a point-mass device"],
        );
        // Unknown keys are syntax errors that name the key.
        fails(
            &pm,
            "a_m = [1.0, 1.0, 2.0]",
            "a_mm = [1.0, 1.0, 2.0]",
            &["a_mm"],
        );

        let sb = spatial();
        fails(
            &sb,
            "convention = \"euler-xyz\"",
            "convention = \"zyx\"",
            &[
                "geometry.convention",
                "\"zyx\"",
                "\"fixed-xyz\"",
                "\"euler-xyz\"",
            ],
        );
        fails(
            &sb,
            "rx_deg = [-10.0, 10.0]",
            "rx_deg = [-10.0, 200.0]",
            &["workspace.rx_deg[1]", "200", "[-180, 180]"],
        );
        fails(
            &sb,
            ", b_m = [-0.2, -0.2, 0.1]",
            "",
            &["geometry.cables[0].b_m is missing"],
        );
    }

    #[test]
    fn cable_counts_outside_the_family_are_refused() {
        let pm = point_mass();
        let start = pm.find("  { a_m = [1.0, 1.0, 2.0] },\n").unwrap();
        let three = pm.replacen("  { a_m = [1.0, 1.0, 2.0] },\n", "", 1);
        assert!(start > 0);
        let msg = parse(&three).expect_err("3 cables accepted").to_string();
        for n in [
            "geometry.cables",
            "3 cables",
            "4 to 12 cables for a point-mass",
        ] {
            assert!(msg.contains(n), "{msg}");
        }
        let sb = spatial();
        let first = sb.find("  { a_m").unwrap();
        let end = first + sb[first..].find('\n').unwrap() + 1;
        let seven = format!("{}{}", &sb[..first], &sb[end..]);
        assert!(
            parse(&seven).is_ok(),
            "7 cables are enough for a spatial body"
        );
        let six_end = first + seven[first..].find('\n').unwrap() + 1;
        let six = format!("{}{}", &seven[..first], &seven[six_end..]);
        let msg = parse(&six).expect_err("6 cables accepted").to_string();
        assert!(msg.contains("7 to 12 cables for a spatial-body"), "{msg}");
    }

    #[test]
    fn degenerate_geometry_is_refused() {
        let pm = point_mass();
        // Two cables from one anchor.
        fails(
            &pm,
            "[1.0, -1.0, 2.0]",
            "[-1.0, -1.0, 2.0]",
            &["geometry.cables[0].a_m and geometry.cables[1].a_m are the same point"],
        );
        // All anchors on one line: W has rank 2 everywhere.
        let line = pm
            .replacen("[-1.0, -1.0, 2.0]", "[-1.0, 0.0, 2.0]", 1)
            .replacen("[1.0, -1.0, 2.0]", "[1.0, 0.0, 2.0]", 1)
            .replacen("[1.0, 1.0, 2.0]", "[2.0, 0.0, 2.0]", 1)
            .replacen("[-1.0, 1.0, 2.0]", "[-2.0, 0.0, 2.0]", 1);
        let msg = parse(&line).expect_err("collinear accepted").to_string();
        assert!(
            msg.contains("dev/test.toml") && msg.contains("one line"),
            "{msg}"
        );
        // A planar body whose attachments all coincide is a point mass.
        let pb = r#"family = "planar-body"
name = "pb"

[geometry]
mass_kg = 1.0
gravity_m_s2 = [0.0, 0.0]
cables = [
  { a_m = [-1.0, -1.0], b_m = [0.0, 0.0] },
  { a_m = [1.0, -1.0], b_m = [0.0, 0.0] },
  { a_m = [1.0, 1.0], b_m = [0.0, 0.0] },
  { a_m = [-1.0, 1.0], b_m = [0.0, 0.0] },
]
"#
        .to_string()
            + COMMON
            + "\n[workspace]\nx_m = [-0.3, 0.3]\ny_m = [-0.3, 0.3]\nphi_deg = [-10.0, 10.0]\n";
        let msg = parse(&pb)
            .expect_err("coincident attachments accepted")
            .to_string();
        assert!(msg.contains("attachments coincide"), "{msg}");
        let good = pb.replacen("b_m = [0.0, 0.0] }", "b_m = [0.1, 0.0] }", 2);
        assert!(parse(&good).is_ok(), "{:?}", parse(&good).err());
        // A spatial body whose attachments all lie on one line cannot turn about it.
        let sb = spatial();
        let mut flat = sb.clone();
        for (from, to) in [
            ("b_m = [-0.2, -0.2, 0.1]", "b_m = [-0.2, 0.0, 0.0]"),
            ("b_m = [0.2, -0.2, 0.1]", "b_m = [0.2, 0.0, 0.0]"),
            ("b_m = [0.2, 0.2, 0.1]", "b_m = [0.1, 0.0, 0.0]"),
            ("b_m = [-0.2, 0.2, 0.1]", "b_m = [-0.1, 0.0, 0.0]"),
        ] {
            assert!(flat.contains(from), "{from}");
            flat = flat.replacen(from, to, 1);
        }
        for (i, to) in [
            "[0.05, 0.0, 0.0]",
            "[-0.05, 0.0, 0.0]",
            "[0.15, 0.0, 0.0]",
            "[-0.15, 0.0, 0.0]",
        ]
        .iter()
        .enumerate()
        {
            let from = [
                "[-0.2, -0.2, -0.1]",
                "[0.2, -0.2, -0.1]",
                "[0.2, 0.2, -0.1]",
                "[-0.2, 0.2, -0.1]",
            ][i];
            assert!(flat.contains(from), "{from}");
            flat = flat.replacen(from, to, 1);
        }
        let msg = parse(&flat)
            .expect_err("collinear attachments accepted")
            .to_string();
        assert!(
            msg.contains("dev/test.toml") && msg.contains("attachments lie on one line"),
            "{msg}"
        );
    }

    #[test]
    fn shipped_general_devices_load() {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../devices");
        for (name, family, dof, cables) in [
            ("suspended-8", "spatial-body", 6, 8),
            ("planar-4", "planar-body", 3, 4),
            ("arm-support-4", "point-mass", 3, 4),
        ] {
            let d = Device::load(format!("{root}/{name}.toml")).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(
                (d.model.family(), d.model.dof(), d.model.cables()),
                (family, dof, cables),
                "{name}"
            );
        }
    }
}
