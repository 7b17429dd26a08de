"""SensingConfig.from_dict: defaults, accepted values, one-line errors."""

from __future__ import annotations

import pytest

from companion.perception import SensingConfig, SensingConfigError


def test_defaults_and_none():
    assert SensingConfig.from_dict(None) == SensingConfig()
    assert SensingConfig.from_dict({}) == SensingConfig()
    cfg = SensingConfig()
    assert (cfg.person_clearance_m, cfg.creep_speed_m_s, cfg.reaction_time_s) == (0.5, 0.2, 0.4)


def test_values_are_taken():
    cfg = SensingConfig.from_dict({"timeout_s": 1, "person_clearance_m": 0.8, "expire_misses": 5,
                                   "blocked_action": "land", "stop_margin_m": 0})
    assert (cfg.timeout_s, cfg.person_clearance_m, cfg.expire_misses, cfg.blocked_action, cfg.stop_margin_m) == \
        (1.0, 0.8, 5, "land", 0.0)


@pytest.mark.parametrize("data, message", [
    ([1, 2], "cfg.yaml: sensing: must be a mapping (got [1, 2])"),
    ({"timeout": 1}, "cfg.yaml: sensing.timeout: unknown key (expected one of timeout_s, "),
    ({"timeout_s": -1}, "cfg.yaml: sensing.timeout_s: must be > 0 (got -1)"),
    ({"timeout_s": 0}, "cfg.yaml: sensing.timeout_s: must be > 0 (got 0)"),
    ({"timeout_s": "2"}, "cfg.yaml: sensing.timeout_s: must be a finite number (got '2')"),
    ({"timeout_s": float("nan")}, "cfg.yaml: sensing.timeout_s: must be a finite number (got nan)"),
    ({"timeout_s": True}, "cfg.yaml: sensing.timeout_s: must be a finite number (got True)"),
    ({"creep_speed_m_s": 0.5}, "cfg.yaml: sensing.creep_speed_m_s: must be > 0 and <= 0.2 (got 0.5)"),
    ({"person_clearance_m": -0.1}, "cfg.yaml: sensing.person_clearance_m: must be >= 0 and <= 5 (got -0.1)"),
    ({"alpha": 1.5}, "cfg.yaml: sensing.alpha: must be > 0 and <= 1 (got 1.5)"),
    ({"expire_misses": 0}, "cfg.yaml: sensing.expire_misses: must be an integer >= 1 (got 0)"),
    ({"expire_misses": 2.5}, "cfg.yaml: sensing.expire_misses: must be an integer >= 1 (got 2.5)"),
    ({"blocked_action": "rtl"}, "cfg.yaml: sensing.blocked_action: must be one of dock, land (got 'rtl')"),
    ({"stale_s": 3.0, "timeout_s": 2.0}, "cfg.yaml: sensing.stale_s: must be <= timeout_s (2) (got 3.0)"),
])
def test_bad_values_are_one_line_errors(data, message):
    with pytest.raises(SensingConfigError) as err:
        SensingConfig.from_dict(data, source="cfg.yaml")
    text = str(err.value)
    assert text.startswith(message) and "\n" not in text
