//! What an autopilot flavour gives a scenario's vehicles: the ArduPilot
//! multirotor tuning and the agent configuration of each flavour.

use crate::link::Flavor;
use crate::vehicle::{AgentConfig, DescentProfile, FlightMode, MissionConfig};

/// The ArduPilot flavour's multirotor tuning, by `[control]` key of the
/// params file: position P 0.8 1/s (ArduCopter's PSC_POSXY_P is 1.0),
/// horizontal velocity P 3.0, I 1.0, D 0.5 (PSC_VELXY_P/I/D 2.0/1.0/0.5 in
/// ArduCopter's own units), at most 6 m/s (WPNAV_SPEED 600 cm/s) and
/// 3.5 m/s² (WPNAV_ACCEL 350 cm/s²) horizontally. Found by a sweep against
/// the measured ArduCopter SITL flight (`docs/references.md` F1) to meet
/// every limit of `mavswarm validate`'s comparison; the descent (LAND_SPEED
/// 0.5 m/s below 10 m) is the flavour's [`DescentProfile::ARDUPILOT`].
pub const ARDUPILOT_MULTIROTOR_TUNING: crate::airframe::ParamDefaults =
    crate::airframe::ParamDefaults {
        kind: crate::params::VehicleKind::Multirotor,
        table: "control",
        values: &[
            ("pos_p", 0.8),
            ("vel_xy_p", 3.0),
            ("vel_xy_i", 1.0),
            ("vel_xy_d", 0.5),
            ("speed_xy_max_mps", 6.0),
            ("accel_xy_max_mps2", 3.5),
        ],
    };

/// The params defaults a flavour gives its vehicles, applied where the
/// flavour is chosen (a scenario's fleet, a spawn) before the user's
/// params file or inline table, whose values win: the ArduPilot tuning of
/// multirotors ([`ARDUPILOT_MULTIROTOR_TUNING`]); PX4 keeps the airframe's
/// own values.
pub fn flavor_param_defaults(flavor: Flavor) -> Option<&'static crate::airframe::ParamDefaults> {
    match flavor {
        Flavor::Px4 => None,
        Flavor::Ardupilot => Some(&ARDUPILOT_MULTIROTOR_TUNING),
    }
}

/// The agent configuration a flavor implies, for the fleet of a scenario
/// and for vehicles spawned while running alike: PX4's OFFBOARD needs a
/// setpoint stream and PX4 holds at the end of a mission; ArduPilot's
/// mission item 0 is home and it stays in AUTO at the end; each has its own
/// default GCS-loss timeout.
pub fn flavor_config(flavor: Flavor) -> AgentConfig {
    AgentConfig {
        guided_needs_stream: flavor == Flavor::Px4,
        follow: match flavor {
            Flavor::Px4 => crate::vehicle::FollowConfig::default(),
            // FOLL_ENABLE 0 and zero offsets (the offset at mode entry).
            Flavor::Ardupilot => crate::vehicle::FollowConfig {
                enabled: false,
                offset_ned_m: Some(crate::math::Vector3::zeros()),
                ..crate::vehicle::FollowConfig::default()
            },
        },
        mission: MissionConfig {
            home_item: flavor == Flavor::Ardupilot,
            hold_at_end: flavor == Flavor::Px4,
            ignore_autocontinue: flavor == Flavor::Ardupilot,
        },
        datalink_loss_timeout_s: flavor.default_datalink_loss_timeout_s(),
        start_mode: match flavor {
            Flavor::Px4 => FlightMode::Hold,
            Flavor::Ardupilot => FlightMode::Manual,
        },
        after_takeoff: match flavor {
            Flavor::Px4 => FlightMode::Hold,
            Flavor::Ardupilot => FlightMode::Guided,
        },
        reposition_in_guided: flavor == Flavor::Ardupilot,
        guided_takeoff_required: flavor == Flavor::Ardupilot,
        ardupilot_mode_rules: flavor == Flavor::Ardupilot,
        guided_like_auto: flavor == Flavor::Ardupilot,
        rtl_to_rally: flavor == Flavor::Ardupilot,
        keep_mode_after_disarm: flavor == Flavor::Ardupilot,
        takeoff_only_on_ground: flavor == Flavor::Ardupilot,
        land_detector_all_modes: flavor == Flavor::Px4,
        descent: match flavor {
            Flavor::Px4 => DescentProfile::PX4,
            Flavor::Ardupilot => DescentProfile::ARDUPILOT,
        },
        // PX4 GF_ACTION 2 Hold, ArduPilot FENCE_ACTION 1 RTL.
        fence: crate::vehicle::FenceConfig {
            action: match flavor {
                Flavor::Px4 => crate::vehicle::FenceAction::Hold,
                Flavor::Ardupilot => crate::vehicle::FenceAction::ReturnToLaunch,
            },
            ..crate::vehicle::FenceConfig::default()
        },
        ..AgentConfig::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Real;
    use crate::scenario::Scenario;
    use std::path::Path;

    fn control_of(text: &str, file: &Path) -> crate::control::multirotor::McGains {
        let w = Scenario::parse(file, text, &[])
            .expect("scenario")
            .build_world();
        w.agents[0]
            .multirotor()
            .expect("a multirotor")
            .params
            .control
    }

    /// Issue 23: an ArduPilot-flavoured quad from a scenario flies the
    /// flavour's tuning, a PX4 one the airframe's own gains, and a params
    /// file's own values win over the tuning (the keys it leaves out get
    /// the tuning).
    #[test]
    fn ardupilot_quads_get_the_tuning_and_a_params_file_still_wins() {
        let here = Path::new("<test>");
        let px4 = control_of("[[fleet]]\nparams = \"quad\"\n", here);
        let ap = control_of(
            "[[fleet]]\nparams = \"quad\"\nflavor = \"ardupilot\"\n",
            here,
        );
        let tuned = |c: &crate::control::multirotor::McGains| {
            [
                c.pos_p,
                c.vel_xy_p,
                c.vel_xy_i,
                c.vel_xy_d,
                c.speed_xy_max_mps,
                c.accel_xy_max_mps2,
            ]
        };
        let want: Vec<Real> = ARDUPILOT_MULTIROTOR_TUNING
            .values
            .iter()
            .map(|(_, v)| *v)
            .collect();
        assert_eq!(tuned(&ap).to_vec(), want);
        assert_eq!(tuned(&ap), [0.8, 3.0, 1.0, 0.5, 6.0, 3.5]);
        // PX4 keeps the built-in quad's values (params/quad.toml).
        assert_eq!(tuned(&px4), [0.95, 4.0, 0.4, 0.2, 5.0, 5.0]);
        // Everything else is the airframe's under either flavour.
        assert_eq!(ap.att_rp_p, px4.att_rp_p);
        assert_eq!(ap.vel_z_p, px4.vel_z_p);

        // A params file that sets pos_p and vel_xy_i and leaves the other
        // tuned keys out.
        let dir = std::env::temp_dir().join(format!("mavswarm-ap-tuning-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let tuned_keys: Vec<&str> = ARDUPILOT_MULTIROTOR_TUNING
            .values
            .iter()
            .map(|(k, _)| *k)
            .collect();
        let mut params: String = crate::airframe::BUILTIN
            .iter()
            .find(|(n, _)| *n == "quad")
            .unwrap()
            .1
            .lines()
            .filter(|l| !tuned_keys.iter().any(|k| l.starts_with(&format!("{k} "))))
            .map(|l| format!("{l}\n"))
            .collect();
        params = params.replace("[control]\n", "[control]\npos_p = 0.9\nvel_xy_i = 0.3\n");
        std::fs::write(dir.join("mine.toml"), params).unwrap();
        let file = dir.join("scen.toml");
        let mine = control_of(
            "[[fleet]]\nparams = \"mine.toml\"\nflavor = \"ardupilot\"\n",
            &file,
        );
        assert_eq!(tuned(&mine), [0.9, 3.0, 0.3, 0.5, 6.0, 3.5]);
        // The same file under PX4 has the quad's defaults where it is silent.
        let mine_px4 = control_of("[[fleet]]\nparams = \"mine.toml\"\n", &file);
        assert_eq!(
            tuned(&mine_px4)[..3],
            [
                0.9,
                crate::control::multirotor::McGains::default().vel_xy_p,
                0.3
            ]
        );
        // An inline table: its own values win as well.
        let inline = control_of(
            &format!(
                "[[fleet]]\nflavor = \"ardupilot\"\n[fleet.inline]\n{}",
                std::fs::read_to_string(dir.join("mine.toml"))
                    .unwrap()
                    .replace("\n[", "\n[fleet.inline.")
            ),
            here,
        );
        assert_eq!(tuned(&inline), [0.9, 3.0, 0.3, 0.5, 6.0, 3.5]);
        std::fs::remove_dir_all(&dir).ok();
    }
}
