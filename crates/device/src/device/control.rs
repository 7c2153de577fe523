//! The `[control]` section of a device file: how the controller drives this device (tension
//! objective, saturation policy, the shoulder's arm-force limit, the protective stop's gains,
//! the adaptive controller's and the tunnel's gains). Every key is optional; a missing key
//! takes the family's default ([`Control::defaults`]).
//!
//! Force-like values are in N on a planar device and N·m on the shoulder and the wrist,
//! stiffnesses in N/m or N·m/rad, dampings in N·s/m or N·m·s/rad (as the patient's in a
//! scenario file). Lengths and angles carry their unit in the key (`_m` on a planar device,
//! `_deg` on an angular one); everything is SI (rad) once loaded.
//!
//! ```toml
//! [control]
//! objective = "min-norm"            # or "min-sum" (Shao et al., eq 14)
//! saturation = "scale-assistance"   # or "scale-all" (the Sophia paper's), "clamp"
//! max_assistance = 60.0             # largest requested assistance (N or N·m)
//! arm_force_limit_n = 3.0           # shoulder only: the LAFI (eq 12) limit
//!
//! [control.stop]                    # the protective stop (SafeHold, Fault)
//! damping = 60.0                    # brake
//! stiffness = 600.0                 # pose hold once at rest
//! rest_speed_m_s = 0.005            # rest_speed_deg_s on angular devices
//! ramp_s = 0.2                      # failed sensing: ramp to the gravity-holding tensions
//! max_wrench = 40.0                 # largest brake/hold wrench
//!
//! [control.adaptive]                # assist-as-needed (Rosati et al. eq 5)
//! kp = 150.0
//! kd = 20.0
//! lambda = 10.0
//! gamma = 400.0
//! forgetting = 0.1
//! max_param = 400.0
//!
//! [control.tunnel]                  # impedance tunnel with help on stall
//! half_width_m = 0.01               # half_width_deg on angular devices
//! stiffness = 500.0
//! damping = 5.0
//! help_rate = 20.0                  # N/s or N·m/s
//! help_max = 15.0
//! stall_s = 0.5
//! ```

use cdpr_core::solve::Objective;
use serde::{Deserialize, Serialize};

use super::Model;
use crate::error::FileError;
use crate::validate::{Validator, closed, positive};

/// What the controller does when the cables cannot exert the whole request within `f_max`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Saturation {
    /// The device's own load held in full, the largest feasible part of the assistance on
    /// top, with `f_min ≤ f ≤ f_max` in the distribution (the default).
    ScaleAssistance,
    /// The Sophia paper's: the minimum-norm solution without upper bound, the whole tension
    /// vector scaled until its most loaded cable is at `f_max` (a cable that would fall
    /// below `f_min` is held at `f_min`).
    ScaleAll,
    /// No scaling: the minimum-norm solution without upper bound, each cable clamped at
    /// `f_max` on its own (the paper's fig. 7 baseline).
    Clamp,
}

impl Saturation {
    /// The name used in device files.
    pub fn name(self) -> &'static str {
        match self {
            Saturation::ScaleAssistance => "scale-assistance",
            Saturation::ScaleAll => "scale-all",
            Saturation::Clamp => "clamp",
        }
    }
}

/// The protective stop (SafeHold and Fault): brake, then hold the pose reached.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StopGains {
    /// Brake damping (N·s/m or N·m·s/rad).
    pub damping: f64,
    /// Stiffness of the pose hold once at rest (N/m or N·m/rad).
    pub stiffness: f64,
    /// Speed below which the device counts as at rest and its pose is held (m/s or rad/s).
    pub rest_speed: f64,
    /// With failed sensing: time to ramp the last valid tensions to the gravity-holding ones (s).
    pub ramp_time: f64,
    /// Largest brake or hold wrench (N or N·m).
    pub max_wrench: f64,
}

/// The adaptive assist-as-needed controller (`F = Y·â − Kp·e − Kd·ė`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AdaptiveGains {
    /// Kp (N/m or N·m/rad).
    pub kp: f64,
    /// Kd (N·s/m or N·m·s/rad).
    pub kd: f64,
    /// Sliding-surface slope λ (1/s).
    pub lambda: f64,
    /// Adaptation gain γ (N per m/s per unit basis, or N·m per rad/s).
    pub gamma: f64,
    /// Forgetting rate ρ (1/s).
    pub forgetting: f64,
    /// Largest Frobenius norm of a parameter matrix (N or N·m).
    pub max_param: f64,
}

/// The impedance tunnel around the nominal path, with help on lack of progress.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TunnelGains {
    /// Half-width of the force-free tunnel (m or rad).
    pub half_width: f64,
    /// Wall stiffness (N/m or N·m/rad).
    pub stiffness: f64,
    /// Lateral damping outside the tunnel (N·s/m or N·m·s/rad).
    pub damping: f64,
    /// Growth of the help along the path once stalled (N/s or N·m/s).
    pub help_rate: f64,
    /// Largest help (N or N·m).
    pub help_max: f64,
    /// Time without progress before the help starts (s).
    pub stall_time: f64,
}

/// The `[control]` section, in SI.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Control {
    /// Objective of the tension distribution.
    #[serde(serialize_with = "objective_name")]
    pub objective: Objective,
    /// Saturation policy.
    pub saturation: Saturation,
    /// Largest requested assistance (N or N·m).
    pub max_assistance: f64,
    /// The shoulder's limit on LAFI, the force the cables press along the arm (N); `None`:
    /// no limit.
    pub arm_force_limit: Option<f64>,
    /// The protective stop.
    pub stop: StopGains,
    /// The adaptive controller.
    pub adaptive: AdaptiveGains,
    /// The tunnel.
    pub tunnel: TunnelGains,
}

fn objective_name<S: serde::Serializer>(o: &Objective, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(match o {
        Objective::MinNorm => "min-norm",
        Objective::MinSum => "min-sum",
    })
}

impl Control {
    /// The defaults of `model`'s family, tuned on the shipped devices (devices/*.toml, which
    /// state every value; see docs/CONTROL.md for how they were chosen). The general
    /// families get the planar values as placeholders: no controller drives them yet, and
    /// their device files may not have a `[control]` section.
    pub fn defaults(model: &Model) -> Self {
        match model {
            Model::Planar3(_) | Model::Planar4(_) | Model::General(_) => Control {
                objective: Objective::MinNorm,
                saturation: Saturation::ScaleAssistance,
                max_assistance: 60.0,
                arm_force_limit: None,
                stop: StopGains {
                    damping: 20.0,
                    stiffness: 100.0,
                    rest_speed: 0.005,
                    ramp_time: 0.2,
                    max_wrench: 40.0,
                },
                adaptive: AdaptiveGains {
                    kp: 150.0,
                    kd: 20.0,
                    lambda: 10.0,
                    gamma: 100.0,
                    forgetting: 0.1,
                    max_param: 400.0,
                },
                tunnel: TunnelGains {
                    half_width: 0.01,
                    stiffness: 500.0,
                    damping: 20.0,
                    help_rate: 20.0,
                    help_max: 15.0,
                    stall_time: 0.5,
                },
            },
            Model::Shao(_) => Control {
                objective: Objective::MinSum,
                saturation: Saturation::ScaleAssistance,
                max_assistance: 3.0,
                arm_force_limit: None,
                stop: StopGains {
                    damping: 2.0,
                    stiffness: 8.0,
                    rest_speed: 1f64.to_radians(),
                    ramp_time: 0.2,
                    max_wrench: 2.0,
                },
                adaptive: AdaptiveGains {
                    kp: 3.0,
                    kd: 0.3,
                    lambda: 5.0,
                    gamma: 5.0,
                    forgetting: 0.1,
                    max_param: 10.0,
                },
                tunnel: TunnelGains {
                    half_width: 3f64.to_radians(),
                    stiffness: 3.0,
                    damping: 0.6,
                    help_rate: 1.0,
                    help_max: 1.0,
                    stall_time: 0.5,
                },
            },
            Model::Wrist(_) => Control {
                objective: Objective::MinNorm,
                saturation: Saturation::ScaleAssistance,
                max_assistance: 0.5,
                arm_force_limit: None,
                stop: StopGains {
                    damping: 0.05,
                    stiffness: 0.2,
                    rest_speed: 2f64.to_radians(),
                    ramp_time: 0.2,
                    max_wrench: 0.3,
                },
                adaptive: AdaptiveGains {
                    kp: 0.5,
                    kd: 0.04,
                    lambda: 5.0,
                    gamma: 0.5,
                    forgetting: 0.1,
                    max_param: 0.3,
                },
                tunnel: TunnelGains {
                    half_width: 3f64.to_radians(),
                    stiffness: 1.0,
                    damping: 0.05,
                    help_rate: 0.5,
                    help_max: 0.1,
                    stall_time: 0.5,
                },
            },
        }
    }
}

// ---------------------------------------------------------------------------------------
// File schema.

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct ControlFile {
    objective: Option<String>,
    saturation: Option<String>,
    max_assistance: Option<f64>,
    arm_force_limit_n: Option<f64>,
    stop: Option<StopFile>,
    adaptive: Option<AdaptiveFile>,
    tunnel: Option<TunnelFile>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct StopFile {
    damping: Option<f64>,
    stiffness: Option<f64>,
    rest_speed_m_s: Option<f64>,
    rest_speed_deg_s: Option<f64>,
    ramp_s: Option<f64>,
    max_wrench: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct AdaptiveFile {
    kp: Option<f64>,
    kd: Option<f64>,
    lambda: Option<f64>,
    gamma: Option<f64>,
    forgetting: Option<f64>,
    max_param: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct TunnelFile {
    half_width_m: Option<f64>,
    half_width_deg: Option<f64>,
    stiffness: Option<f64>,
    damping: Option<f64>,
    help_rate: Option<f64>,
    help_max: Option<f64>,
    stall_s: Option<f64>,
}

/// Units of the family, for the allowed ranges in messages.
struct Units {
    angular: bool,
    force: &'static str,
    stiffness: &'static str,
    damping: &'static str,
}

impl Units {
    fn of(model: &Model) -> Self {
        if matches!(model, Model::Planar3(_) | Model::Planar4(_)) {
            Units {
                angular: false,
                force: "N",
                stiffness: "N/m",
                damping: "N·s/m",
            }
        } else {
            Units {
                angular: true,
                force: "N·m",
                stiffness: "N·m/rad",
                damping: "N·m·s/rad",
            }
        }
    }
}

impl Validator<'_> {
    /// A value given as `keys.0` in `units.0` on a planar device or as `keys.1` in
    /// `units.1` (degrees based) on an angular one, in SI (degrees → rad).
    #[allow(clippy::too_many_arguments)]
    fn length_or_angle(
        &self,
        section: &str,
        keys: (&str, &str),
        units: (&'static str, &'static str),
        values: (Option<f64>, Option<f64>),
        default: f64,
        max: (f64, f64),
        angular: bool,
    ) -> Result<f64, FileError> {
        let (right, wrong, given, other) = if angular {
            (keys.1, keys.0, values.1, values.0)
        } else {
            (keys.0, keys.1, values.0, values.1)
        };
        if other.is_some() {
            return Err(self.range(
                &format!("{section}.{wrong}"),
                "given",
                format!("`{section}.{right}` on this device"),
            ));
        }
        let field = format!("{section}.{right}");
        if angular {
            let d = self.opt(
                &field,
                given,
                default.to_degrees(),
                positive(max.1).with_unit(units.1),
            )?;
            Ok(d.to_radians())
        } else {
            self.opt(&field, given, default, positive(max.0).with_unit(units.0))
        }
    }

    /// Validates the `[control]` section against the family's defaults.
    pub(super) fn control(
        &self,
        f: Option<&ControlFile>,
        model: &Model,
    ) -> Result<Control, FileError> {
        let d = Control::defaults(model);
        let empty = ControlFile::default();
        let f = f.unwrap_or(&empty);
        let u = Units::of(model);
        let objective = match f.objective.as_deref() {
            None => d.objective,
            Some("min-norm") => Objective::MinNorm,
            Some("min-sum") => Objective::MinSum,
            Some(o) => {
                return Err(self.range(
                    "control.objective",
                    format!("\"{o}\""),
                    "\"min-norm\" or \"min-sum\"",
                ));
            }
        };
        let saturation = match f.saturation.as_deref() {
            None => d.saturation,
            Some("scale-assistance") => Saturation::ScaleAssistance,
            Some("scale-all") => Saturation::ScaleAll,
            Some("clamp") => Saturation::Clamp,
            Some(o) => {
                return Err(self.range(
                    "control.saturation",
                    format!("\"{o}\""),
                    "\"scale-assistance\", \"scale-all\" or \"clamp\"",
                ));
            }
        };
        let arm_force_limit = match (f.arm_force_limit_n, model) {
            (None, _) => d.arm_force_limit,
            (Some(v), Model::Shao(_)) => Some(self.opt(
                "control.arm_force_limit_n",
                Some(v),
                0.0,
                positive(1e5).with_unit("N"),
            )?),
            (Some(_), _) => {
                return Err(self.range(
                    "control.arm_force_limit_n",
                    "given",
                    "only on a shoulder (family = \"shao\") device",
                ));
            }
        };
        let max_assistance = self.opt(
            "control.max_assistance",
            f.max_assistance,
            d.max_assistance,
            closed(0.0, 1e5).with_unit(u.force),
        )?;
        let s = f.stop.as_ref();
        let sd = d.stop;
        let g = |v: Option<&StopFile>, k: fn(&StopFile) -> Option<f64>| v.and_then(k);
        let stop = StopGains {
            damping: self.opt(
                "control.stop.damping",
                g(s, |s| s.damping),
                sd.damping,
                closed(0.0, 1e5).with_unit(u.damping),
            )?,
            stiffness: self.opt(
                "control.stop.stiffness",
                g(s, |s| s.stiffness),
                sd.stiffness,
                closed(0.0, 1e6).with_unit(u.stiffness),
            )?,
            rest_speed: self.length_or_angle(
                "control.stop",
                ("rest_speed_m_s", "rest_speed_deg_s"),
                ("m/s", "deg/s"),
                (g(s, |s| s.rest_speed_m_s), g(s, |s| s.rest_speed_deg_s)),
                sd.rest_speed,
                (1.0, 90.0),
                u.angular,
            )?,
            ramp_time: self.opt(
                "control.stop.ramp_s",
                g(s, |s| s.ramp_s),
                sd.ramp_time,
                positive(10.0).with_unit("s"),
            )?,
            max_wrench: self.opt(
                "control.stop.max_wrench",
                g(s, |s| s.max_wrench),
                sd.max_wrench,
                closed(0.0, 1e5).with_unit(u.force),
            )?,
        };
        let a = f.adaptive.as_ref();
        let ad = d.adaptive;
        let ga = |k: fn(&AdaptiveFile) -> Option<f64>| a.and_then(k);
        let adaptive = AdaptiveGains {
            kp: self.opt(
                "control.adaptive.kp",
                ga(|a| a.kp),
                ad.kp,
                closed(0.0, 1e6).with_unit(u.stiffness),
            )?,
            kd: self.opt(
                "control.adaptive.kd",
                ga(|a| a.kd),
                ad.kd,
                closed(0.0, 1e5).with_unit(u.damping),
            )?,
            lambda: self.opt(
                "control.adaptive.lambda",
                ga(|a| a.lambda),
                ad.lambda,
                closed(0.0, 1e3).with_unit("1/s"),
            )?,
            gamma: self.opt(
                "control.adaptive.gamma",
                ga(|a| a.gamma),
                ad.gamma,
                closed(0.0, 1e6),
            )?,
            forgetting: self.opt(
                "control.adaptive.forgetting",
                ga(|a| a.forgetting),
                ad.forgetting,
                closed(0.0, 100.0).with_unit("1/s"),
            )?,
            max_param: self.opt(
                "control.adaptive.max_param",
                ga(|a| a.max_param),
                ad.max_param,
                closed(0.0, 1e5).with_unit(u.force),
            )?,
        };
        let t = f.tunnel.as_ref();
        let td = d.tunnel;
        let gt = |k: fn(&TunnelFile) -> Option<f64>| t.and_then(k);
        let tunnel = TunnelGains {
            half_width: self.length_or_angle(
                "control.tunnel",
                ("half_width_m", "half_width_deg"),
                ("m", "deg"),
                (gt(|t| t.half_width_m), gt(|t| t.half_width_deg)),
                td.half_width,
                (1.0, 90.0),
                u.angular,
            )?,
            stiffness: self.opt(
                "control.tunnel.stiffness",
                gt(|t| t.stiffness),
                td.stiffness,
                closed(0.0, 1e6).with_unit(u.stiffness),
            )?,
            damping: self.opt(
                "control.tunnel.damping",
                gt(|t| t.damping),
                td.damping,
                closed(0.0, 1e5).with_unit(u.damping),
            )?,
            help_rate: self.opt(
                "control.tunnel.help_rate",
                gt(|t| t.help_rate),
                td.help_rate,
                closed(0.0, 1e5).with_unit(if u.angular { "N·m/s" } else { "N/s" }),
            )?,
            help_max: self.opt(
                "control.tunnel.help_max",
                gt(|t| t.help_max),
                td.help_max,
                closed(0.0, 1e5).with_unit(u.force),
            )?,
            stall_time: self.opt(
                "control.tunnel.stall_s",
                gt(|t| t.stall_s),
                td.stall_time,
                positive(60.0).with_unit("s"),
            )?,
        };
        Ok(Control {
            objective,
            saturation,
            max_assistance,
            arm_force_limit,
            stop,
            adaptive,
            tunnel,
        })
    }
}
