"""Component values: strict parsing, and one clear error line for a bad value."""

import re

import pytest

from bioflight.analysis.cli import main
from bioflight.analysis.errors import ValueFormatError
from bioflight.analysis.spice_numbers import parse_spice_number
from bioflight.analysis.values import ensure_values_file, read_values


@pytest.mark.parametrize("text, value", [("1.1k", 1100.0), ("470n", 470e-9), ("2.2meg", 2.2e6),
                                         ("0.47u", 0.47e-6), ("20kohm", 20e3), ("1e3", 1000.0),
                                         ("1M", 1e-3), ("3.3pF", 3.3e-12)])
def test_valid_numbers(text, value):
    assert parse_spice_number(text, "X") == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("text, words", [("-1k", "must be positive"), ("1.1kk", "letters after the scale"),
                                         ("abc", "not a SPICE number"), ("0", "must be positive"),
                                         ("1.1kx", "letters after the scale")])
def test_malformed_numbers(text, words):
    with pytest.raises(ValueFormatError, match=words) as err:
        parse_spice_number(text, "values.inc:3: RS")
    assert "values.inc:3: RS" in str(err.value)


def test_values_file_matches_table_3_1():
    """Table 3.1 of the dissertation, read back from the file generated from the schematic."""
    v = read_values()
    assert (v["RS"], v["CS"], v["RF"], v["CF"]) == pytest.approx((1.1e3, 1e-6, 20e3, 0.47e-6))
    assert all(v[f"RC{k}"] == pytest.approx(1e3) for k in range(1, 5))
    assert all(v[f"RP{k}"] == pytest.approx(1e3) for k in range(1, 5))


@pytest.mark.parametrize("bad", ["-1k", "1.1kk", "abc"])
def test_cli_reports_bad_value_in_one_line(tmp_path, capsys, bad):
    text = re.sub(r"\bRF=\S+", f"RF={bad}", ensure_values_file().read_text())
    broken = tmp_path / "values.inc"
    broken.write_text(text)
    code = main(["check", "--values", str(broken), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1
    assert "values.inc" in err[0] and "RF" in err[0] and bad in err[0]
    assert "Traceback" not in err[0]
