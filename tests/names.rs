//! The setting enums' names: every name parses to its value and prints back as itself, and an
//! unknown name is an error that lists the names (the command line and the JSON outputs rely
//! on both).

use hart::frame::Rebuild;
use hart::golden::raygen::Offset;
use hart::golden::Ist;
use hart::names::Named;
use hart::render::KernelKind;
use std::str::FromStr;

fn round_trip<T: Named + FromStr<Err = String> + std::fmt::Display + std::fmt::Debug + PartialEq>() {
    assert!(!T::NAMES.is_empty());
    for n in T::NAMES {
        let v: T = n.parse().unwrap();
        assert_eq!(v.to_string(), *n);
        assert_eq!(v.name(), *n);
    }
    let e = "no-such-name".parse::<T>().unwrap_err();
    assert!(T::NAMES.iter().all(|n| e.contains(n)), "{e}");
}

#[test]
fn setting_enums_round_trip_through_their_names() {
    round_trip::<Ist>();
    round_trip::<Offset>();
    round_trip::<Rebuild>();
    round_trip::<KernelKind>();
    for (v, n) in [
        (serde_json::to_value(Ist::Watertight).unwrap(), Ist::Watertight.name()),
        (serde_json::to_value(Offset::Epsilon).unwrap(), Offset::Epsilon.name()),
        (serde_json::to_value(Rebuild::Heuristic).unwrap(), Rebuild::Heuristic.name()),
        (serde_json::to_value(KernelKind::Emulate).unwrap(), KernelKind::Emulate.name()),
    ] {
        assert_eq!(v, n, "serde and the name agree");
    }
}
