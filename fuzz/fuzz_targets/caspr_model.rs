//! CASPR's model reader (`cdpr_device::caspr::parse`) on arbitrary text: the input up to its
//! first NUL byte is the bodies file, the rest the cables file; seeded with models written
//! in CASPR's format (`fuzz/seeds/caspr_model`).
//!
//! Promises checked on every model that reads: its joint's pose length, a finite mass ≥ 0
//! and finite centre of mass, between dof + 1 and 12 cables, each with finite attachments
//! and 0 ≤ force_min ≤ force_max, force_max > 0, and a planar model in its plane. Then the
//! conversion into a device file (`cdpr_device::import::caspr_device`) either refuses it
//! or gives a device of the joint's family with as many cables, whose text reads back.

#![no_main]

use cdpr_device::caspr::{self, CasprJoint};
use cdpr_device::import;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (bodies, cables) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let (Ok(bodies), Ok(cables)) = (std::str::from_utf8(bodies), std::str::from_utf8(cables))
    else {
        return;
    };
    let Ok(m) = caspr::parse(bodies, "bodies.xml", cables, "cables.xml", None) else {
        return;
    };
    let dof = m.joint.dof();
    assert_eq!(m.q_initial.len(), dof, "q_initial {:?}", m.q_initial);
    assert!(m.q_initial.iter().all(|q| q.is_finite()));
    assert!(m.mass_kg.is_finite() && m.mass_kg >= 0.0, "mass {}", m.mass_kg);
    assert!(m.com_m.iter().all(|x| x.is_finite()));
    assert!(
        (dof + 1..=caspr::MAX_CABLES).contains(&m.cables.len()),
        "{} cables for {} DOF",
        m.cables.len(),
        dof
    );
    for c in &m.cables {
        assert!(c.frame_m.iter().chain(&c.body_m).all(|x| x.is_finite()), "{c:?}");
        assert!(
            0.0 <= c.f_min_n && c.f_min_n <= c.f_max_n && c.f_max_n > 0.0,
            "bounds {} {}",
            c.f_min_n,
            c.f_max_n
        );
        if m.joint == CasprJoint::PlanarXy {
            assert!(c.frame_m[2] == 0.0 && c.body_m[2] == 0.0, "{c:?}");
        }
    }
    let src = import::Source {
        bodies: "bodies.xml",
        cables: "cables.xml",
        name: None,
    };
    if let Ok(c) = import::caspr_device(&m, &src, std::path::Path::new("out.toml")) {
        let family = match m.joint {
            CasprJoint::TranslationalXyz => "point-mass",
            CasprJoint::PlanarXy => "planar-body",
            CasprJoint::SpatialEulerXyz => "spatial-body",
        };
        assert_eq!(c.device.model.family(), family);
        assert_eq!(c.device.model.cables(), m.cables.len());
        let back = cdpr_device::Device::parse(&c.toml, std::path::Path::new("out.toml"));
        assert!(back.is_ok(), "{back:?}");
    }
});
