//! CASPR's single-body models: its `bodies` and `cables` XML files read into one
//! [`CasprModel`], for conversion into a device file.
//!
//! CASPR (Lau et al., "CASPR: a comprehensive cable-robot analysis and simulation platform
//! for the research community", IROS 2016) describes a robot in two files: the bodies
//! (`<bodies_system><links><link_rigid num=… name=…>` with a `<joint type=… q_initial=…>`
//! and `<physical>` data) and the cables (`<cables default_cable_set=…><cable_set id=…>`
//! with `<cable_ideal name=… attachment_reference=…>` elements: `force_min`, `force_max`
//! and two attachments, one on link 0, the frame, and one on link 1, the body).
//!
//! What maps: one `link_rigid` whose joint is `T_XYZ` (a spatial point mass), `PLANAR_XY`
//! (a planar rigid body: x, y, rotation about z) or `SPATIAL_EULER_XYZ` (a spatial rigid
//! body, `R = Rx(a)·Ry(b)·Rz(g)`), and `cable_ideal` cables with two attachments.
//! Everything else (several links, other joints, other cable models, attachments between
//! bodies) is refused naming the element. Locations are CASPR's: metres, in the frame for
//! link 0 and in the body frame for link 1, relative to the joint (`attachment_reference =
//! "joint"`, the default) or to the centre of mass (`"com"`, converted here).

use std::path::Path;

use roxmltree::{Document, Node};

use crate::input::{self, InputError, TOML_LIMIT};

/// Most cables a model may have.
pub const MAX_CABLES: usize = 12;

/// The joint of CASPR's one body, as the families of cdpr read it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CasprJoint {
    /// `T_XYZ`: a spatial point mass, pose `(x, y, z)`.
    TranslationalXyz,
    /// `PLANAR_XY`: a planar rigid body, pose `(x, y, θ)`.
    PlanarXy,
    /// `SPATIAL_EULER_XYZ`: a spatial rigid body, pose `(x, y, z, a, b, g)` with
    /// `R = Rx(a)·Ry(b)·Rz(g)`.
    SpatialEulerXyz,
}

impl CasprJoint {
    /// CASPR's name of the joint.
    pub fn name(self) -> &'static str {
        match self {
            CasprJoint::TranslationalXyz => "T_XYZ",
            CasprJoint::PlanarXy => "PLANAR_XY",
            CasprJoint::SpatialEulerXyz => "SPATIAL_EULER_XYZ",
        }
    }

    /// The number of pose coordinates.
    pub fn dof(self) -> usize {
        match self {
            CasprJoint::TranslationalXyz | CasprJoint::PlanarXy => 3,
            CasprJoint::SpatialEulerXyz => 6,
        }
    }

    fn parse(s: &str) -> Option<Self> {
        match s {
            "T_XYZ" => Some(CasprJoint::TranslationalXyz),
            "PLANAR_XY" => Some(CasprJoint::PlanarXy),
            "SPATIAL_EULER_XYZ" => Some(CasprJoint::SpatialEulerXyz),
            _ => None,
        }
    }
}

/// One cable: where it leaves the frame and where it meets the body.
#[derive(Clone, Debug, PartialEq)]
pub struct CasprCable {
    /// CASPR's name of the cable.
    pub name: String,
    /// The exit point on the frame, in the frame (m).
    pub frame_m: [f64; 3],
    /// The attachment on the body, in the body frame relative to the joint (m).
    pub body_m: [f64; 3],
    /// The least tension (N).
    pub f_min_n: f64,
    /// The largest tension (N).
    pub f_max_n: f64,
}

/// A single-body CASPR model.
#[derive(Clone, Debug, PartialEq)]
pub struct CasprModel {
    /// The body's name.
    pub body: String,
    /// Its joint.
    pub joint: CasprJoint,
    /// Its mass (kg).
    pub mass_kg: f64,
    /// Its centre of mass in the body frame, relative to the joint (m).
    pub com_m: [f64; 3],
    /// The initial pose, in CASPR's coordinates (m and rad).
    pub q_initial: Vec<f64>,
    /// The cable set that was read.
    pub cable_set: String,
    /// Its cables.
    pub cables: Vec<CasprCable>,
}

/// Why a CASPR model could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// A file could not be read.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A file is not well-formed XML.
    #[error("{file}: not XML: {detail}")]
    Xml {
        /// The file.
        file: String,
        /// The parser's reason, with its position.
        detail: String,
    },
    /// An element or attribute the model needs is missing.
    #[error("{file}: {element} is missing{detail}")]
    Missing {
        /// The file.
        file: String,
        /// The element or attribute, with its path.
        element: String,
        /// More context (starts with `; ` when present).
        detail: String,
    },
    /// A number is not one, or not finite, or out of its range.
    #[error("{file}: {element} = {value:?}: {expected}")]
    Value {
        /// The file.
        file: String,
        /// Where.
        element: String,
        /// The text found.
        value: String,
        /// What is allowed.
        expected: String,
    },
    /// The model uses what cdpr does not model.
    #[error("{file}: {element}: {reason}")]
    Unsupported {
        /// The file.
        file: String,
        /// The element, as written (`<link_rigid num="2" name="arm">`, …).
        element: String,
        /// What cannot be mapped, and what can.
        reason: String,
    },
}

/// Reads `bodies` and `cables` (paths) and the cable set `cable_set` (default: the file's
/// `default_cable_set`).
pub fn load(
    bodies: &Path,
    cables: &Path,
    cable_set: Option<&str>,
) -> Result<CasprModel, ImportError> {
    let b = input::read_text(bodies, TOML_LIMIT, "a CASPR bodies file")?;
    let c = input::read_text(cables, TOML_LIMIT, "a CASPR cables file")?;
    parse(
        &b,
        &input::shown(bodies),
        &c,
        &input::shown(cables),
        cable_set,
    )
}

/// Parses the two files' texts (`bodies_name`, `cables_name` name them in errors).
pub fn parse(
    bodies: &str,
    bodies_name: &str,
    cables: &str,
    cables_name: &str,
    cable_set: Option<&str>,
) -> Result<CasprModel, ImportError> {
    let bdoc = document(bodies, bodies_name)?;
    let cdoc = document(cables, cables_name)?;
    let body = read_body(&bdoc, bodies_name)?;
    let (set, cables) = read_cables(&cdoc, cables_name, cable_set, &body)?;
    Ok(CasprModel {
        body: body.name,
        joint: body.joint,
        mass_kg: body.mass_kg,
        com_m: body.com_m,
        q_initial: body.q_initial,
        cable_set: set,
        cables,
    })
}

fn document<'a>(text: &'a str, file: &str) -> Result<Document<'a>, ImportError> {
    // DTDs are refused by roxmltree's default options; CASPR's files declare one.
    let opts = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..roxmltree::ParsingOptions::default()
    };
    Document::parse_with_options(text, opts).map_err(|e| ImportError::Xml {
        file: file.to_string(),
        detail: e.to_string(),
    })
}

struct Body {
    name: String,
    joint: CasprJoint,
    mass_kg: f64,
    com_m: [f64; 3],
    q_initial: Vec<f64>,
}

/// The element as written, for messages: `<tag a="v" …>`.
fn shown(n: Node<'_, '_>) -> String {
    let mut s = format!("<{}", n.tag_name().name());
    for a in n.attributes() {
        s.push_str(&format!(
            " {}=\"{}\"",
            a.name(),
            input::excerpt(a.value(), 40)
        ));
    }
    s.push('>');
    s
}

fn child<'a, 'i>(
    n: Node<'a, 'i>,
    tag: &str,
    file: &str,
    path: &str,
) -> Result<Node<'a, 'i>, ImportError> {
    n.children()
        .find(|c| c.has_tag_name(tag))
        .ok_or_else(|| ImportError::Missing {
            file: file.to_string(),
            element: format!("{path}/{tag}"),
            detail: String::new(),
        })
}

fn numbers(text: &str, file: &str, at: &str, n: usize) -> Result<Vec<f64>, ImportError> {
    let bad = |expected: String| ImportError::Value {
        file: file.to_string(),
        element: at.to_string(),
        value: input::excerpt(text.trim(), 80),
        expected,
    };
    let v: Vec<f64> = text
        .split_whitespace()
        .map(str::parse::<f64>)
        .collect::<Result<_, _>>()
        .map_err(|_| bad(format!("{n} numbers separated by spaces")))?;
    if v.len() != n {
        return Err(bad(format!("{n} numbers, found {}", v.len())));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(bad("finite numbers".into()));
    }
    Ok(v)
}

fn vec3(text: &str, file: &str, at: &str) -> Result<[f64; 3], ImportError> {
    let v = numbers(text, file, at, 3)?;
    Ok([v[0], v[1], v[2]])
}

fn number(text: &str, file: &str, at: &str) -> Result<f64, ImportError> {
    Ok(numbers(text, file, at, 1)?[0])
}

fn read_body(doc: &Document<'_>, file: &str) -> Result<Body, ImportError> {
    let root = doc.root_element();
    if !root.has_tag_name("bodies_system") {
        return Err(ImportError::Unsupported {
            file: file.into(),
            element: shown(root),
            reason: "the root of a CASPR bodies file is <bodies_system>".into(),
        });
    }
    let links = child(root, "links", file, "bodies_system")?;
    let mut bodies = links.children().filter(Node::is_element);
    let Some(link) = bodies.next() else {
        return Err(ImportError::Missing {
            file: file.into(),
            element: "bodies_system/links/link_rigid".into(),
            detail: "; the model has no body".into(),
        });
    };
    if let Some(other) = bodies.next() {
        return Err(ImportError::Unsupported {
            file: file.into(),
            element: shown(other),
            reason: "multi-link bodies are not supported: cdpr models one rigid body (or point mass) moved by the cables".into(),
        });
    }
    if !link.has_tag_name("link_rigid") {
        return Err(ImportError::Unsupported {
            file: file.into(),
            element: shown(link),
            reason: "only <link_rigid> bodies map".into(),
        });
    }
    let name = link.attribute("name").unwrap_or("body").to_string();
    let path = "bodies_system/links/link_rigid";
    let joint_el = child(link, "joint", file, path)?;
    let jtype = joint_el
        .attribute("type")
        .ok_or_else(|| ImportError::Missing {
            file: file.into(),
            element: format!("{path}/joint@type"),
            detail: String::new(),
        })?;
    let joint = CasprJoint::parse(jtype).ok_or_else(|| ImportError::Unsupported {
        file: file.into(),
        element: shown(joint_el),
        reason: format!(
            "joint type {jtype:?} does not map to a cdpr family; supported: T_XYZ (spatial point mass), PLANAR_XY (planar rigid body), SPATIAL_EULER_XYZ (spatial rigid body)"
        ),
    })?;
    let q_initial = match joint_el.attribute("q_initial") {
        Some(q) => numbers(q, file, &format!("{path}/joint@q_initial"), joint.dof())?,
        None => vec![0.0; joint.dof()],
    };
    let physical = child(link, "physical", file, path)?;
    let ppath = format!("{path}/physical");
    let mass_el = child(physical, "mass", file, &ppath)?;
    let mass_kg = number(mass_el.text().unwrap_or(""), file, &format!("{ppath}/mass"))?;
    if mass_kg < 0.0 {
        return Err(ImportError::Value {
            file: file.into(),
            element: format!("{ppath}/mass"),
            value: mass_kg.to_string(),
            expected: "a mass ≥ 0 kg".into(),
        });
    }
    let com_el = child(physical, "com_location", file, &ppath)?;
    let com_m = vec3(
        com_el.text().unwrap_or(""),
        file,
        &format!("{ppath}/com_location"),
    )?;
    if joint == CasprJoint::PlanarXy && com_m[2] != 0.0 {
        return Err(ImportError::Unsupported {
            file: file.into(),
            element: format!("{ppath}/com_location"),
            reason: "a PLANAR_XY body's centre of mass must lie in the plane (z = 0)".into(),
        });
    }
    Ok(Body {
        name,
        joint,
        mass_kg,
        com_m,
        q_initial,
    })
}

fn read_cables(
    doc: &Document<'_>,
    file: &str,
    want: Option<&str>,
    body: &Body,
) -> Result<(String, Vec<CasprCable>), ImportError> {
    let root = doc.root_element();
    if !root.has_tag_name("cables") {
        return Err(ImportError::Unsupported {
            file: file.into(),
            element: shown(root),
            reason: "the root of a CASPR cables file is <cables>".into(),
        });
    }
    let id = match want.or(root.attribute("default_cable_set")) {
        Some(id) => id.to_string(),
        None => {
            return Err(ImportError::Missing {
                file: file.into(),
                element: "cables@default_cable_set".into(),
                detail: "; give the cable set with --cable-set".into(),
            });
        }
    };
    let sets: Vec<Node<'_, '_>> = root
        .children()
        .filter(|n| n.has_tag_name("cable_set"))
        .collect();
    let Some(set) = sets.iter().find(|s| s.attribute("id") == Some(id.as_str())) else {
        let ids: Vec<&str> = sets.iter().filter_map(|s| s.attribute("id")).collect();
        return Err(ImportError::Missing {
            file: file.into(),
            element: format!("cables/cable_set id={:?}", input::excerpt(&id, 40)),
            detail: format!("; the file has: {}", ids.join(", ")),
        });
    };
    let mut cables = Vec::new();
    for (i, c) in set.children().filter(Node::is_element).enumerate() {
        if !c.has_tag_name("cable_ideal") {
            return Err(ImportError::Unsupported {
                file: file.into(),
                element: shown(c),
                reason: "only <cable_ideal> cables map (massless, inextensible, two attachments)"
                    .into(),
            });
        }
        if cables.len() == MAX_CABLES {
            return Err(ImportError::Unsupported {
                file: file.into(),
                element: shown(c),
                reason: format!("more than {MAX_CABLES} cables"),
            });
        }
        let name = c
            .attribute("name")
            .map_or_else(|| format!("cable {}", i + 1), str::to_string);
        let at = format!("cable_set {id:?}/cable_ideal {name:?}");
        let from_com = match c.attribute("attachment_reference").unwrap_or("joint") {
            "joint" => false,
            "com" => true,
            other => {
                return Err(ImportError::Value {
                    file: file.into(),
                    element: format!("{at}@attachment_reference"),
                    value: input::excerpt(other, 40),
                    expected: "\"joint\" or \"com\"".into(),
                });
            }
        };
        let props = child(c, "properties", file, &at)?;
        let f_min_n = number(
            child(props, "force_min", file, &at)?.text().unwrap_or(""),
            file,
            &format!("{at}/properties/force_min"),
        )?;
        let f_max_n = number(
            child(props, "force_max", file, &at)?.text().unwrap_or(""),
            file,
            &format!("{at}/properties/force_max"),
        )?;
        if !(0.0 <= f_min_n && f_min_n <= f_max_n && f_max_n > 0.0) {
            return Err(ImportError::Value {
                file: file.into(),
                element: format!("{at}/properties"),
                value: format!("force_min {f_min_n}, force_max {f_max_n}"),
                expected: "0 ≤ force_min ≤ force_max, force_max > 0 (N)".into(),
            });
        }
        let atts: Vec<Node<'_, '_>> = child(c, "attachments", file, &at)?
            .children()
            .filter(|n| n.has_tag_name("attachment"))
            .collect();
        if atts.len() != 2 {
            return Err(ImportError::Unsupported {
                file: file.into(),
                element: shown(c),
                reason: format!(
                    "{} attachments: only cables from the frame (link 0) to the body (link 1), two attachments, map",
                    atts.len()
                ),
            });
        }
        let mut frame = None;
        let mut on_body = None;
        for a in &atts {
            let link_text = child(*a, "link", file, &format!("{at}/attachment"))?
                .text()
                .unwrap_or("")
                .trim()
                .to_string();
            let loc = vec3(
                child(*a, "location", file, &format!("{at}/attachment"))?
                    .text()
                    .unwrap_or(""),
                file,
                &format!("{at}/attachment/location"),
            )?;
            match link_text.as_str() {
                "0" => frame = Some(loc),
                "1" => on_body = Some(loc),
                other => {
                    return Err(ImportError::Value {
                        file: file.into(),
                        element: format!("{at}/attachment/link"),
                        value: input::excerpt(other, 40),
                        expected: "0 (the frame) or 1 (the body)".into(),
                    });
                }
            }
        }
        let (Some(frame_m), Some(mut body_m)) = (frame, on_body) else {
            return Err(ImportError::Unsupported {
                file: file.into(),
                element: shown(c),
                reason: "a cable must run from the frame (link 0) to the body (link 1)".into(),
            });
        };
        if from_com {
            for (b, c) in body_m.iter_mut().zip(body.com_m) {
                *b += c;
            }
        }
        if body.joint == CasprJoint::PlanarXy && (frame_m[2] != 0.0 || body_m[2] != 0.0) {
            return Err(ImportError::Unsupported {
                file: file.into(),
                element: format!("{at}/attachments"),
                reason: "a PLANAR_XY robot's attachments must lie in the plane (z = 0)".into(),
            });
        }
        cables.push(CasprCable {
            name,
            frame_m,
            body_m,
            f_min_n,
            f_max_n,
        });
    }
    let least = body.joint.dof() + 1;
    if cables.len() < least {
        return Err(ImportError::Unsupported {
            file: file.into(),
            element: format!("cable_set {id:?}"),
            reason: format!(
                "{} cable(s): a {} body needs at least {least} to be held by tensions",
                cables.len(),
                body.joint.name()
            ),
        });
    }
    Ok((id, cables))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bodies file in CASPR's format: one spatial body.
    const BODIES: &str = r#"<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE bodies_system SYSTEM "bodies.dtd">
<bodies_system>
  <links display_range="-2 2 -2 2 0 3" view_angle="-30 30">
    <link_rigid num="1" name="platform">
      <joint type="SPATIAL_EULER_XYZ" q_initial="0.1 -0.2 1.0 0 0 0.3"/>
      <physical>
        <mass>12.5</mass>
        <com_location>0.0 0.0 0.05</com_location>
        <end_location>0 0 0</end_location>
        <inertia ref="com"><Ixx>1</Ixx><Iyy>1</Iyy><Izz>1</Izz><Ixy>0</Ixy><Ixz>0</Ixz><Iyz>0</Iyz></inertia>
      </physical>
      <parent><num>0</num><location>0 0 0</location></parent>
    </link_rigid>
  </links>
</bodies_system>"#;

    /// A cables file with `n` cables of the given reference, in two sets.
    fn cables(n: usize, reference: &str) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<cables default_cable_set=\"main\">\n  <cable_set id=\"main\">\n",
        );
        for i in 0..n {
            let a = i as f64 * std::f64::consts::TAU / n as f64;
            s.push_str(&format!(
                "    <cable_ideal name=\"c{i}\" attachment_reference=\"{reference}\">\n      <properties><force_min>10</force_min><force_max>500</force_max></properties>\n      <attachments>\n        <attachment><link>0</link><location>{} {} 2.5</location></attachment>\n        <attachment><link>1</link><location>{} {} {}</location></attachment>\n      </attachments>\n    </cable_ideal>\n",
                2.0 * a.cos(),
                2.0 * a.sin(),
                0.2 * a.cos(),
                0.2 * a.sin(),
                if i % 2 == 0 { 0.1 } else { -0.1 }
            ));
        }
        s.push_str("  </cable_set>\n  <cable_set id=\"empty\"></cable_set>\n</cables>\n");
        s
    }

    #[test]
    fn a_spatial_model_reads_with_its_pose_mass_and_cables() {
        let m = parse(BODIES, "b.xml", &cables(8, "joint"), "c.xml", None).unwrap();
        assert_eq!(m.joint, CasprJoint::SpatialEulerXyz);
        assert_eq!(m.body, "platform");
        assert_eq!(m.mass_kg, 12.5);
        assert_eq!(m.com_m, [0.0, 0.0, 0.05]);
        assert_eq!(m.q_initial, vec![0.1, -0.2, 1.0, 0.0, 0.0, 0.3]);
        assert_eq!(m.cable_set, "main");
        assert_eq!(m.cables.len(), 8);
        assert_eq!(m.cables[0].frame_m, [2.0, 0.0, 2.5]);
        assert_eq!(m.cables[0].body_m, [0.2, 0.0, 0.1]);
        assert_eq!((m.cables[3].f_min_n, m.cables[3].f_max_n), (10.0, 500.0));
    }

    #[test]
    fn com_referenced_attachments_are_moved_to_the_joint() {
        let m = parse(BODIES, "b.xml", &cables(8, "com"), "c.xml", None).unwrap();
        assert_eq!(m.cables[0].body_m, [0.2, 0.0, 0.1 + 0.05]);
    }

    fn err(bodies: &str, cables: &str, set: Option<&str>) -> String {
        match parse(bodies, "b.xml", cables, "c.xml", set) {
            Ok(m) => panic!("accepted: {m:?}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn what_does_not_map_is_refused_naming_the_element() {
        let two_links = BODIES.replace(
            "  </links>",
            "    <link_rigid num=\"2\" name=\"arm\"><joint type=\"R_X\"/></link_rigid>\n  </links>",
        );
        let e = err(&two_links, &cables(8, "joint"), None);
        assert!(
            e.contains("<link_rigid num=\"2\" name=\"arm\">") && e.contains("multi-link"),
            "{e}"
        );
        let revolute = BODIES.replace("SPATIAL_EULER_XYZ", "R_X");
        let e = err(&revolute, &cables(8, "joint"), None);
        assert!(
            e.contains("joint type \"R_X\"") && e.contains("PLANAR_XY"),
            "{e}"
        );
        let vsd = cables(8, "joint")
            .replacen("<cable_ideal", "<cable_vsd", 1)
            .replacen("</cable_ideal>", "</cable_vsd>", 1);
        let e = err(BODIES, &vsd, None);
        assert!(e.contains("<cable_vsd") && e.contains("cable_ideal"), "{e}");
        let three = cables(8, "joint").replacen(
            "</attachments>",
            "<attachment><link>1</link><location>0 0 0</location></attachment></attachments>",
            1,
        );
        let e = err(BODIES, &three, None);
        assert!(e.contains("3 attachments"), "{e}");
        let e = err(BODIES, &cables(6, "joint"), None);
        assert!(e.contains("6 cable(s)") && e.contains("at least 7"), "{e}");
        let e = err(BODIES, &cables(8, "joint"), Some("other"));
        assert!(
            e.contains("cable_set id=\"other\"") && e.contains("main, empty"),
            "{e}"
        );
    }

    #[test]
    fn bad_numbers_name_the_element_and_the_value() {
        let e = err(
            &BODIES.replace("<mass>12.5", "<mass>-1"),
            &cables(8, "joint"),
            None,
        );
        assert!(e.contains("physical/mass") && e.contains("≥ 0 kg"), "{e}");
        let e = err(
            &BODIES.replace(
                "q_initial=\"0.1 -0.2 1.0 0 0 0.3\"",
                "q_initial=\"0 0 NaN 0 0 0\"",
            ),
            &cables(8, "joint"),
            None,
        );
        assert!(e.contains("q_initial") && e.contains("finite"), "{e}");
        let e = err(
            BODIES,
            &cables(8, "joint").replacen("<force_max>500", "<force_max>5", 1),
            None,
        );
        assert!(e.contains("force_min 10, force_max 5"), "{e}");
        let e = err(
            BODIES,
            &cables(8, "joint").replacen("2.5</location>", "2.5 1</location>", 1),
            None,
        );
        assert!(e.contains("3 numbers, found 4"), "{e}");
        let e = err("<bodies_system><links>", &cables(8, "joint"), None);
        assert!(e.starts_with("b.xml: not XML"), "{e}");
    }

    #[test]
    fn a_planar_model_must_lie_in_its_plane() {
        let planar = BODIES
            .replace("SPATIAL_EULER_XYZ", "PLANAR_XY")
            .replace("q_initial=\"0.1 -0.2 1.0 0 0 0.3\"", "q_initial=\"0 0 0\"")
            .replace("0.0 0.0 0.05", "0.0 0.0 0.0");
        let e = err(&planar, &cables(4, "joint"), None);
        assert!(e.contains("must lie in the plane"), "{e}");
        let flat = cables(4, "joint")
            .replace(" 2.5</location>", " 0</location>")
            .replace(" 0.1</location>", " 0</location>")
            .replace(" -0.1</location>", " 0</location>");
        let m = parse(&planar, "b.xml", &flat, "c.xml", None).unwrap();
        assert_eq!((m.joint, m.cables.len()), (CasprJoint::PlanarXy, 4));
    }
}
