//! The `serde` feature: a controller's configuration written to a file and read back equal,
//! a hand-written settings file read as meant, and the reports round-trip.
#![cfg(feature = "serde")]

use std::time::Duration;

use cgmres::{
    Dummies, GmresInfo, HeldInput, Horizon, InitInfo, InitSettings, Integrator, Method, Prediction,
    Recovery, SafetyInfo, Settings, UpdateInfo,
};

/// A configuration file as an application would keep it.
#[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Config {
    solver: Settings,
    init: InitSettings,
    dummies: Dummies,
    bound: Method,
}

#[test]
fn settings_round_trip_through_toml() {
    let config = Config {
        solver: Settings {
            sampling_time: 2e-3,
            zeta: Some(500.0),
            kmax: 7,
            stages: 40,
            horizon: Horizon::growing(1.5, 2.0),
            integrator: Integrator::Rk4 { substeps: 3 },
            measure_error_after: false,
            recovery: Recovery {
                threshold: 0.5,
                budget: cgmres::Budget::Evaluations(30),
                krylov: 12,
                follow_path: true,
            },
            prediction: Prediction {
                integrator: Integrator::Rk4 { substeps: 2 },
                input: HeldInput::Updated,
            },
            precondition_dummies: Some(true),
            ..Settings::default()
        },
        init: InitSettings {
            tolerance: 1e-10,
            ..InitSettings::default()
        },
        dummies: Dummies::ClosedForm,
        bound: Method::RelaxedBarrier {
            weight: 1e-3,
            delta: 0.05,
        },
    };
    let text = toml::to_string(&config).unwrap();
    let back: Config = toml::from_str(&text).unwrap();
    assert_eq!(back, config, "{text}");
    // The defaults survive too, and recovery off, whose threshold is infinite (TOML writes
    // `inf`).
    let defaults = Config {
        solver: Settings::default(),
        init: InitSettings::default(),
        dummies: Dummies::default(),
        bound: Method::Dummy { weight: 0.1 },
    };
    let text = toml::to_string(&defaults).unwrap();
    assert_eq!(toml::from_str::<Config>(&text).unwrap(), defaults, "{text}");
    let off = Config {
        solver: Settings {
            recovery: Recovery::OFF,
            ..Settings::default()
        },
        ..defaults
    };
    let text = toml::to_string(&off).unwrap();
    assert!(text.contains("threshold = inf"), "{text}");
    assert_eq!(toml::from_str::<Config>(&text).unwrap(), off, "{text}");
}

#[test]
fn a_partial_settings_file_takes_the_defaults_for_the_rest() {
    // A misspelt key is an error, not a setting silently left at its default.
    let typo = "[solver]\nstage = 50\n[init]\n";
    let err = toml::from_str::<Config>(typo).unwrap_err().to_string();
    assert!(err.contains("stage"), "{err}");
    let text = r#"
        dummies = "Unknowns"
        bound = { Barrier = { weight = 0.01 } }

        [solver]
        stages = 50
        integrator = { Rk4 = { substeps = 2 } }
        horizon = { final_length = 1.0, rate = 0.0 }
        prediction = { input = "Updated" }

        [init]
        max_iterations = 10
    "#;
    let config: Config = toml::from_str(text).unwrap();
    let expected = Config {
        solver: Settings {
            stages: 50,
            integrator: Integrator::Rk4 { substeps: 2 },
            horizon: Horizon::fixed(1.0),
            prediction: Prediction {
                input: HeldInput::Updated,
                ..Prediction::default()
            },
            ..Settings::default()
        },
        init: InitSettings {
            max_iterations: 10,
            ..InitSettings::default()
        },
        dummies: Dummies::Unknowns,
        bound: Method::Barrier { weight: 0.01 },
    };
    assert_eq!(config, expected);
    assert!(config.solver.validate().is_ok());
}

#[test]
fn reports_round_trip_through_json() {
    let update = UpdateInfo {
        error_before: 1.25e-3,
        error_after: Some(3.5e-4),
        error_stepped: Some(2e-3),
        error_estimate: Some(3.4e-4),
        gmres: GmresInfo {
            iterations: 10,
            residual: 2e-9,
            relative_residual: 1e-7,
        },
        step: 0.5,
        recovery_evaluations: 4,
        error_recovered: Some(0.1),
        state_fraction: Some(0.25),
        parameter_fraction: Some(0.125),
        relaxed: true,
        recovery_undone: true,
        elapsed: Duration::from_nanos(61_234),
    };
    let json = serde_json::to_string(&update).unwrap();
    assert_eq!(
        serde_json::from_str::<UpdateInfo>(&json).unwrap(),
        update,
        "{json}"
    );
    let init = InitInfo {
        converged: true,
        iterations: 6,
        error: 4e-11,
        elapsed: Duration::from_micros(812),
    };
    let json = serde_json::to_string(&init).unwrap();
    assert_eq!(
        serde_json::from_str::<InitInfo>(&json).unwrap(),
        init,
        "{json}"
    );
    let safety = SafetyInfo {
        moved: true,
        inside: false,
        predictions: 7,
    };
    let json = serde_json::to_string(&safety).unwrap();
    assert_eq!(
        serde_json::from_str::<SafetyInfo>(&json).unwrap(),
        safety,
        "{json}"
    );
}

#[test]
fn default_settings_round_trip_through_json() {
    let json = serde_json::to_string(&Settings::default()).unwrap();
    let back: Settings = serde_json::from_str(&json).unwrap();
    assert_eq!(back, Settings::default());
    // JSON has no infinity: recovery off, its threshold +∞, is written as null and read back
    // as +∞.
    let off = Settings {
        recovery: Recovery::OFF,
        ..Settings::default()
    };
    let json = serde_json::to_string(&off).unwrap();
    assert!(json.contains("\"threshold\":null"), "{json}");
    let back: Settings = serde_json::from_str(&json).unwrap();
    assert_eq!(back, off);
    assert_eq!(back.recovery.threshold, f64::INFINITY);
    // A finite threshold stays a number.
    let s = Settings {
        recovery: Recovery {
            threshold: 1e-3,
            ..Recovery::default()
        },
        ..Settings::default()
    };
    let json = serde_json::to_string(&s).unwrap();
    assert_eq!(serde_json::from_str::<Settings>(&json).unwrap(), s);
}

#[test]
fn a_horizon_table_with_one_key_takes_the_other_from_the_default() {
    let s: Settings = toml::from_str("horizon = { rate = 2.0 }").unwrap();
    assert_eq!(s.horizon, Horizon::growing(1.0, 2.0));
    let s: Settings = toml::from_str("horizon = { final_length = 0.5 }").unwrap();
    assert_eq!(s.horizon, Horizon::fixed(0.5));
    let s: Settings = serde_json::from_str(r#"{"horizon": {"rate": 3.0}}"#).unwrap();
    assert_eq!(s.horizon, Horizon::growing(1.0, 3.0));
}
