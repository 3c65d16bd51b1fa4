//! The two TOML config parsers: the companion's `companion.toml` and the trainer's run config.

use companion::config::Args;
use train::config::Config;

/// The companion's config file, as `companion --config FILE` reads it ([`Args::from_file`]:
/// the text through `toml` into [`Args`], then [`Args::resolve`]).
///
/// Checks: no panic; resolved settings keep their documented ranges.
pub fn companion_config(data: &[u8]) {
    // `Args::from_file` reads the file with `read_to_string`: bytes that are not UTF-8 are an
    // I/O error there, before any parsing.
    let Ok(text) = std::str::from_utf8(data) else { return };
    let args: Args = match toml::from_str(text) {
        Ok(args) => args,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    let settings = match args.resolve() {
        Ok(s) => s,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    assert!(settings.policy_period_s.is_finite() && settings.policy_period_s > 0.0);
    assert!(!settings.frame_timeout.is_zero() && !settings.heartbeat_timeout.is_zero());
    assert!(settings.hold_altitude_m.is_none_or(|a| a.is_finite() && a > 0.0));
    assert!(settings.resume_good_frames >= 1);
    let c = &settings.checks;
    assert!((0.0..=1.0).contains(&c.max_invalid_share));
    assert!(c.max_frame_age_s.is_finite() && c.max_frame_age_s >= 0.0);
    assert!((0.0..=1.0).contains(&c.band_fraction), "band fraction {}", c.band_fraction);
}

/// The trainer's config file through [`Config::from_toml_str`] and [`Config::validate`], as
/// `train --config FILE` and a checkpoint's config are read.
///
/// Checks: no panic; a valid config writes out ([`Config::to_toml`]) to a file that reads back to
/// the same, valid config.
pub fn train_config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let config = match Config::from_toml_str(text) {
        Ok(c) => c,
        Err(e) => {
            assert!(!e.is_empty());
            return;
        }
    };
    if let Err(e) = config.validate() {
        assert!(!e.to_string().is_empty());
        return;
    }
    let written = config.to_toml();
    let back = Config::from_toml_str(&written)
        .unwrap_or_else(|e| panic!("to_toml wrote a config that does not read back: {e}"));
    back.validate().expect("a valid config read back is valid");
    assert_eq!(back.to_toml(), written, "the config does not survive a round trip");
}
