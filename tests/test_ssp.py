"""The SSP 1.0 file of the connected system (harness/ssp.py) and its run through fmpy's SSP master."""
from __future__ import annotations

import io
import tempfile
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd, validate_tree
from lxml import etree

from gustrom.builder.export.ssp import NS, SspError, read_ssp, validate_ssd, write_ssp
from gustrom.harness.ssp import simulate_ssp_file
from fmu_driver import Driver

pytestmark = pytest.mark.slow

NAMES = ("GustGenerator", "GustROM", "FlightDynamics6DOF")
GUST = {"H": 30.0, "amplitude": 0.0255, "t_start": 0.1}
T_END, DT = 1.0, 0.002


def _connections_by_name(fmus: dict[str, Path]) -> list[tuple[str, str, str, str]]:
    """Every output of one FMU whose name equals an input name of another FMU."""
    mds = {n: read_model_description(str(p)) for n, p in fmus.items()}
    conns = []
    for a, ma in mds.items():
        for b, mb in mds.items():
            if a != b:
                inputs = {v.name for v in mb.modelVariables if v.causality == "input"}
                conns += [(a, v.name, b, v.name) for v in ma.modelVariables
                          if v.causality == "output" and v.name in inputs]
    return conns


@pytest.fixture(scope="module")
def system(coarse_build, tmp_path_factory):
    out, _ = coarse_build
    fmus = {n: out / "fmus" / f"{n}.fmu" for n in NAMES}
    conns = _connections_by_name(fmus)
    path = write_ssp(tmp_path_factory.mktemp("ssp") / "system.ssp", list(fmus.items()), conns,
                     {"GustGenerator": GUST}, start_time=0.0, stop_time=T_END, step_size=DT)
    return path, fmus, conns


@pytest.fixture(scope="module")
def ssp_run(system):
    path, _, _ = system
    return simulate_ssp_file(path, T_END, DT, ["GustROM.aero.F[3]", "FlightDynamics6DOF.load_factor",
                                               "GustGenerator.gust.w[1]"])


def _count(fmu: Path, causality: str, prefix: str) -> int:
    md = read_model_description(str(fmu))
    return sum(1 for v in md.modelVariables if v.causality == causality and v.name.startswith(prefix))


def test_ssd_valid_and_complete(system) -> None:
    path, fmus, conns = system
    with zipfile.ZipFile(path) as zf:
        root = etree.parse(io.BytesIO(zf.read("SystemStructure.ssd"))).getroot()
        names = zf.namelist()
    assert names == sorted(names) == ["SystemStructure.ssd"] + [f"resources/{n}.fmu" for n in sorted(NAMES)]
    validate_tree(root, "SystemStructureDescription.xsd")  # fmpy's SSP 1.0 schema
    (pset,) = root.findall(".//ssd:ParameterValues/ssv:ParameterSet", namespaces=NS)
    validate_tree(pset, "SystemStructureParameterValues.xsd")
    validate_ssd(root)

    ssd = read_ssd(str(path))  # fmpy's own reader (validates too)
    assert [c.name for c in ssd.system.elements] == list(NAMES)
    assert [c.source for c in ssd.system.elements] == [f"resources/{n}.fmu" for n in NAMES]
    n_g = _count(fmus["GustROM"], "input", "gust.w[")  # gust stations
    assert n_g == _count(fmus["GustGenerator"], "output", "gust.w[") == _count(fmus["GustROM"], "input", "gust.v[") > 0
    found = {(c.startElement, c.startConnector, c.endElement, c.endConnector)
             for c in ssd.system.connections}
    stations = [v.name for v in read_model_description(str(fmus["FlightDynamics6DOF"])).modelVariables
                if v.causality == "input" and v.name.count(".") == 2]       # aero.<station>.<component>
    assert len(stations) == 36                                              # the default aircraft's 6 stations
    # vertical and lateral gust and their rates; motion and its rates; loads; the station loads
    assert len(ssd.system.connections) == len(found) == 4 * n_g + 12 + 6 + len(stations)
    expected = ({("GustGenerator", f"gust.{k}[{i}]", "GustROM", f"gust.{k}[{i}]")
                 for k in ("w", "w_dot", "v", "v_dot") for i in range(1, n_g + 1)}
                | {("FlightDynamics6DOF", f"motion.{k}[{i}]", "GustROM", f"motion.{k}[{i}]")
                   for k in ("dV", "omega", "dV_dot", "omega_dot") for i in (1, 2, 3)}
                | {("GustROM", f"aero.{k}[{i}]", "FlightDynamics6DOF", f"aero.{k}[{i}]")
                   for k in ("F", "M") for i in (1, 2, 3)}
                | {("GustROM", name, "FlightDynamics6DOF", name) for name in stations})
    assert found == expected == set(conns)
    # fmpy parses the inline parameter set (but its simulate_ssp does not apply it)
    (binding,) = ssd.system.elements[0].parameterBindings
    assert {p.name: float(p.value) for p in binding.parameterValues[0].parameters} == GUST

    # connectors carry the FMU's units; the units are defined
    conn = root.find(".//ssd:Component[@name='GustROM']/ssd:Connectors/"
                     "ssd:Connector[@name='aero.F[3]']", namespaces=NS)
    assert conn.get("kind") == "output" and conn.find("ssc:Real", namespaces=NS).get("unit") == "N"
    assert {u.name for u in ssd.units} >= {"N", "N.m", "m/s", "m/s2", "rad/s", "m", "s"}

    info = read_ssp(path)
    assert (info.start_time, info.stop_time, info.step_size) == (0.0, T_END, DT)
    assert info.parameters == {"GustGenerator": GUST}
    assert info.connections == conns


def test_bytes_reproducible(system, tmp_path) -> None:
    path, fmus, conns = system
    # other output folder and a copy of the FMUs elsewhere: same bytes
    copies = {}
    for n, p in fmus.items():
        copies[n] = tmp_path / "copy" / p.name
        copies[n].parent.mkdir(exist_ok=True)
        copies[n].write_bytes(p.read_bytes())
    again = write_ssp(tmp_path / "again.ssp", list(copies.items()), conns, {"GustGenerator": GUST},
                      start_time=0.0, stop_time=T_END, step_size=DT)
    assert again.read_bytes() == path.read_bytes()
    with zipfile.ZipFile(again) as zf:
        assert {i.date_time for i in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}
        for n, p in fmus.items():
            assert zf.read(f"resources/{n}.fmu") == p.read_bytes()


def test_rejects_inconsistent_system(system, tmp_path) -> None:
    _, fmus, conns = system
    comps = list(fmus.items())
    kw = dict(start_time=0.0, stop_time=T_END, step_size=DT)
    with pytest.raises(SspError, match="is not an output"):
        write_ssp(tmp_path / "x.ssp", comps, [("GustROM", "gust.w[1]", "GustGenerator", "H")], **kw)
    with pytest.raises(SspError, match="connected twice"):
        write_ssp(tmp_path / "x.ssp", comps, conns + conns[:1], **kw)
    with pytest.raises(SspError, match="not a \\(non-constant\\) parameter"):
        write_ssp(tmp_path / "x.ssp", comps, conns, {"GustGenerator": {"gust.w[1]": 1.0}}, **kw)
    with pytest.raises(SspError, match="non-finite"):
        write_ssp(tmp_path / "x.ssp", comps, conns, {"GustGenerator": {"H": float("nan")}}, **kw)
    with pytest.raises(SspError, match="whole number of steps"):
        simulate_ssp_file(system[0], 1.0, 0.003)
    assert not (tmp_path / "x.ssp").exists()


def test_simulate_ssp_applies_bindings_and_responds(system, ssp_run) -> None:
    r = ssp_run
    n = round(T_END / DT)
    assert len(r["time"]) == n
    np.testing.assert_allclose(r["time"], DT * np.arange(1, n + 1), rtol=0, atol=1e-12)
    w = r["GustGenerator.gust.w[1]"]
    # amplitude from the bindings (body axes, z down: an up-gust is negative)
    assert np.max(np.abs(w)) == pytest.approx(GUST["amplitude"], rel=1e-3)
    assert np.all(w[r["time"] < GUST["t_start"] - 1e-9] == 0.0)   # t_start from the bindings
    nz = r["FlightDynamics6DOF.load_factor"]
    assert np.all(np.isfinite(nz)) and np.all(np.isfinite(r["GustROM.aero.F[3]"]))
    assert np.ptp(nz) > 1e-4, np.ptp(nz)
    assert np.max(np.abs(r["GustROM.aero.F[3]"])) > 100.0


def test_fmpy_simulate_ssp_ignores_bindings(system) -> None:
    """Documents fmpy: without parameter_set the SSD's bindings are not applied (default
    t_start = 1 s: no gust within the run)."""
    path, _, _ = system
    raw = simulate_ssp(str(path), stop_time=T_END, step_size=DT)
    assert np.all(raw["GustGenerator.gust.w[1]"] == 0.0)
    assert raw["time"][0] == 0.0  # fmpy stamps each row with the start of its step


def test_agrees_with_hand_written_jacobi_loop(system, ssp_run, tmp_path) -> None:
    """fmpy's SSP master is Jacobi: all FMUs step from the previous step's outputs, then the
    outputs are passed on. The same loop on FMU2Slave instances must give the same aero.F[3]."""
    _, fmus, conns = system
    drivers: dict[str, Driver] = {}
    try:
        for name, fmu in fmus.items():
            unzip = Path(tempfile.mkdtemp(dir=tmp_path, prefix=f"{name}_"))  # fresh, never reused
            fmpy.extract(str(fmu), str(unzip))
            drivers[name] = Driver(unzip, read_model_description(str(fmu)))
        for name, d in drivers.items():  # same order of calls as fmpy.ssp.simulation
            d.fmu.setupExperiment(startTime=0.0)
            for k, v in (GUST if name == "GustGenerator" else {}).items():
                d.set(k, v)
            d.fmu.enterInitializationMode()
            d.fmu.exitInitializationMode()
        srcs = [(a, o) for a, o, _, _ in conns]
        dsts = [(b, i) for _, _, b, i in conns]
        # textbook Jacobi starts from the outputs after initialisation; fmpy starts every
        # connector at 0.0. Here they differ by round-off only (motion.dV[1] ~ 1e-14 m/s).
        values = {s: drivers[s[0]].get([s[1]])[0] for s in srcs}
        initial = max(abs(v) for v in values.values())
        assert initial < 1e-9, initial
        n = round(T_END / DT)
        f3, nz = np.empty(n), np.empty(n)
        for k in range(n):
            for (b, i), s in zip(dsts, srcs):
                drivers[b].set(i, values[s])
            for d in drivers.values():
                d.fmu.doStep(currentCommunicationPoint=k * DT, communicationStepSize=DT)
            values = {s: drivers[s[0]].get([s[1]])[0] for s in srcs}
            f3[k] = values[("GustROM", "aero.F[3]")]
            nz[k] = drivers["FlightDynamics6DOF"].get(["load_factor"])[0]
    finally:
        for d in drivers.values():
            d.close()
    ref = ssp_run["GustROM.aero.F[3]"]
    err = np.max(np.abs(ref - f3)) / np.max(np.abs(f3))
    print(f"initial connected outputs max {initial:.3e}; "
          f"aero.F[3]: max |fmpy SSP - hand Jacobi| / max |F3| = {err:.3e}; "
          f"load_factor max abs diff = {np.max(np.abs(ssp_run['FlightDynamics6DOF.load_factor'] - nz)):.3e}")
    assert err <= 1e-9
    np.testing.assert_allclose(ssp_run["FlightDynamics6DOF.load_factor"], nz, rtol=1e-9, atol=0)
