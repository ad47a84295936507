"""Every number field of a model file fed the hostile float table, through every command that
reads it: exit 0, 1 or 2, never a traceback; a refusal is one ``Error:`` line.

``ic_box = [[-1e308, 1e308]]`` (finite ends, infinite width) reached NumPy's sampler and ended
in an ``OverflowError`` traceback in ``classify``, ``follow`` and ``continue``.
"""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from dynsys.cli import main

#: TOML spellings of the values that break numerical code: non-finite, the extremes of double
#: precision, signed zero, subnormals, integers beyond a float, and values of the wrong type.
HOSTILE_FLOATS = ["nan", "inf", "-inf", "1e308", "-1e308", "1.7976931348623157e308", "5e-324",
                  "-5e-324", "1e-308", "0.0", "-0.0", "1e300", "1" + "0" * 30, "-1e16",
                  '"1"', "true", "[]", "{}"]

#: Fields with a number in them: (description, TOML template with {v} for the value).
FIELDS = {
    "parameter": 'a = {v}',
    "bounds": 'a = {{ default = 1.0, bounds = [{v}, 2.0] }}',
    "initial_state": '\n[reference]\ninitial_state = [{v}]',
    "ic_box low": '\n[reference]\nic_box = [[{v}, 1.0]]',
    "ic_box both": '\n[reference]\nic_box = [[-{v}, {v}]]',
}

#: Commands at sizes that finish in a second when the value is accepted.
COMMANDS = {
    "classify": ["classify", "M", "--ics", "2", "--transient", "1"],
    "lyapunov": ["lyapunov", "M", "--T", "1", "--transient", "0"],
    "follow": ["follow", "M", "--sweep", "a=0.5:1:2", "--ics", "2", "--transient", "1",
               "--out", "OUT"],
    "continue": ["continue", "M", "--sweep", "a=0.5:1", "--max-points", "20"],
}


def _model(field: str, value: str) -> str:
    text = FIELDS[field].format(v=value)
    params = text if field in ("parameter", "bounds") else "a = 1.0"
    reference = "" if field in ("parameter", "bounds") else text
    return (f'name = "hostile floats"\nstates = ["x"]\n[parameters]\n{params}\n'
            f'[equations]\nx = "a*x - x**3"\n{reference}\n')


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("field", sorted(FIELDS))
def test_hostile_floats_in_every_field_never_give_a_traceback(tmp_path, command, field):
    runner = CliRunner()
    for i, value in enumerate(HOSTILE_FLOATS):
        path = tmp_path / f"m{i}.toml"
        path.write_text(_model(field, value), encoding="utf-8")
        args = [str(path) if a == "M" else str(tmp_path / f"o{i}.nc") if a == "OUT" else a
                for a in COMMANDS[command]]
        result = runner.invoke(main, args)
        where = f"{field} = {value}: dynsys {' '.join(args)}"
        assert result.exception is None or isinstance(result.exception, SystemExit), (
            f"{where} raised {result.exception!r}")
        assert result.exit_code in (0, 1, 2), where
        assert "Traceback" not in result.output, where
        if result.exit_code == 2:
            errors = [line for line in result.output.splitlines() if line.startswith("Error")]
            assert len(errors) == 1, f"{where}: {result.output}"
