"""ROM FMUs taking the vertical and the lateral gust at once (issue 13): native FMI 2.0 and 3.0 and pythonfmu
FMUs of a random two-direction model have the inputs gust.w[i], then gust.v[i] (rates likewise), the same
model description, and outputs equal to each other and to an independent SciPy reference to 1e-9; the native
resource's direction bits must fit the inputs."""
from __future__ import annotations

import numpy as np
import pytest
from fmu_driver import max_rel_error
from native_support import NG, NativeRom, refused_resource, rewrite_payload, small_model
from test_native_rom_fmu import POOL, _structure, _variables, assert_flavours_agree, native_run

from gustrom.builder.export import native_fmu
from gustrom.core.signals import MOTION_INPUTS, MOTION_RATES


@pytest.fixture(autouse=True)
def _free_python_instances():
    yield
    POOL.free_all()


@pytest.fixture(scope="module", params=["coupled", "aero"])
def rom(request, tmp_path_factory):
    r = NativeRom(request.param, tmp_path_factory.mktemp(f"lateral_{request.param}"),
                  small_model(request.param, direction="vertical+lateral"))
    yield r
    r.close_all()


def test_inputs_are_the_vertical_then_the_lateral_stations_in_every_flavour(rom) -> None:
    motion = [s.name for s in MOTION_INPUTS] if rom.kind == "aero" else []
    rates = [s.name for s in MOTION_RATES] if rom.kind == "aero" else []
    stations = range(1, NG + 1)
    expected = (motion + [f"gust.w[{i}]" for i in stations] + [f"gust.v[{i}]" for i in stations]
                + rates + [f"gust.w_dot[{i}]" for i in stations] + [f"gust.v_dot[{i}]" for i in stations])
    assert rom.inputs == expected
    for version in (2, 3):
        assert _variables(rom.fmi[version].md) == _variables(rom.python.md)
        assert _structure(rom.fmi[version].md)[:2] == _structure(rom.python.md)[:2]


def test_outputs_match_pythonfmu_and_the_reference_and_fmi3_equals_fmi2(rom) -> None:
    assert_flavours_agree(rom, 11)


def test_the_lateral_inputs_alone_drive_the_outputs(rom) -> None:
    """gust.v and gust.v_dot only (the vertical inputs 0): the outputs are the reference's, not zero."""
    h, n = 0.02, 100
    v = rom.random_inputs(n, 12)
    lateral = [k for k, name in enumerate(rom.inputs) if name.startswith("gust.v")]
    v[:, [k for k in range(v.shape[1]) if k not in lateral]] = 0.0
    y = native_run(rom, 2, v, h)
    assert np.max(np.abs(y)) > 0.1
    assert max_rel_error(y, rom.reference(v, h)) < 1e-9


@pytest.mark.parametrize("bits, text", [
    (2, "a {block} taking directions 2 with 3 gust stations and 2 monitoring stations has {one} inputs"),
    (0, "directions 0: expected 1 (vertical), 2 (lateral) or 3 (both)"),
    (4, "directions 4: expected 1 (vertical), 2 (lateral) or 3 (both)")])
def test_direction_bits_that_do_not_fit_the_inputs_are_refused(rom, tmp_path, bits, text) -> None:
    """The payload's direction field (1 gust.w, 2 gust.v, 3 both) must match the number of gust inputs."""
    data = rewrite_payload((rom.fmi[2].unz / "resources" / native_fmu.RESOURCE_FILE).read_bytes(),
                           lambda p: p[:16] + int(bits).to_bytes(4, "little") + p[20:])
    block = "CoupledGustROM" if rom.kind == "coupled" else "GustROM"
    one = NG + (6 if rom.kind == "aero" else 0)
    refused_resource(rom, 2, tmp_path / "unz", data, True, text.format(block=block, one=one))
