"""Hostile and broken FMUs: each is refused with an error naming the FMU and the problem,
and no temporary folder is left behind."""

from __future__ import annotations

import stat
import tempfile
import zipfile
from pathlib import Path

import pytest

from hydrocomp.fmu import (
    FMUComponent,
    FMUImportError,
    UnpackedFMU,
    cosimulate,
    description,
    extract_fmu,
)
from hydrocomp.fmu.crosscheck import cross_check

from .conftest import OscillatorModel

MINIMAL_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="{version}" modelName="m" guid="{{1}}"
    instantiationToken="{{1}}">
  <ModelExchange modelIdentifier="m"/>
  <ModelVariables/>
  <ModelStructure/>
</fmiModelDescription>
"""


@pytest.fixture(autouse=True)
def no_leftover_folders(monkeypatch):
    """Every test here must remove the folders it unzipped into, also on errors (the folders
    this process creates are tracked: other processes share the temporary directory)."""
    created: list[str] = []
    mkdtemp = tempfile.mkdtemp

    def tracked(*args, **kwargs):
        created.append(mkdtemp(*args, **kwargs))
        return created[-1]

    monkeypatch.setattr(description.tempfile, "mkdtemp", tracked)
    yield
    assert [d for d in created if Path(d).exists()] == []


def _zip(path: Path, entries: dict[str, bytes], *, symlinks: dict[str, str] | None = None
         ) -> Path:
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in entries.items():
            archive.writestr(name, data)
        for name, target in (symlinks or {}).items():
            info = zipfile.ZipInfo(name)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            archive.writestr(info, target)
    return path


def _md(version: str = "2.0") -> bytes:
    return MINIMAL_MD.format(version=version).encode()


@pytest.fixture(scope="module")
def oscillator_fmu(export_cache):
    return export_cache(OscillatorModel(), "osc", "2.0", "both")


@pytest.mark.parametrize(("entry", "problem"), [
    ("/etc/evil.txt", "has an absolute path"),
    ("../evil.txt", "climbs out of the FMU with '..'"),
    ("resources/../../evil.txt", "climbs out of the FMU with '..'"),
    ("C:/evil.txt", "has an absolute path"),
    ("..\\evil.txt", "climbs out of the FMU with '..'"),
])
def test_entries_outside_the_folder_are_refused(tmp_path, entry, problem):
    path = _zip(tmp_path / "evil.fmu", {"modelDescription.xml": _md(), entry: b"x"})
    with pytest.raises(FMUImportError, match=rf"FMU 'evil.fmu': the archive entry "
                                             rf".* {problem}; refusing to unzip it"):
        UnpackedFMU(path)
    assert not (tmp_path.parent / "evil.txt").exists()
    target = tmp_path / "out"
    target.mkdir()
    with pytest.raises(FMUImportError, match=problem):
        extract_fmu(path, target)
    assert list(target.iterdir()) == []  # checked before anything is written


def test_symbolic_links_are_refused(tmp_path):
    path = _zip(tmp_path / "link.fmu", {"modelDescription.xml": _md()},
                symlinks={"resources/passwd": "/etc/passwd"})
    with pytest.raises(FMUImportError, match=r"FMU 'link.fmu': the archive entry "
                                             r"'resources/passwd' is a symbolic link"):
        UnpackedFMU(path)


def test_not_a_zip_archive(tmp_path):
    path = tmp_path / "text.fmu"
    path.write_text("not a zip")
    with pytest.raises(FMUImportError, match="FMU 'text.fmu' is not a valid zip archive"):
        UnpackedFMU(path)
    with pytest.raises(FMUImportError, match="does not exist"):
        UnpackedFMU(tmp_path / "missing.fmu")


def test_missing_model_description(tmp_path):
    path = _zip(tmp_path / "empty.fmu", {"resources/readme.txt": b"nothing here"})
    with pytest.raises(FMUImportError, match="FMU 'empty.fmu': has no modelDescription.xml"):
        UnpackedFMU(path)


@pytest.mark.parametrize(("text", "problem"), [
    (b"<fmiModelDescription fmiVersion='2.0'", "malformed modelDescription.xml: "),
    (b"<html/>", "the root element is <html>, not <fmiModelDescription>"),
    (b"<fmiModelDescription/>", "no fmiVersion attribute"),
])
def test_malformed_model_description(tmp_path, text, problem):
    path = _zip(tmp_path / "bad.fmu", {"modelDescription.xml": text})
    with pytest.raises(FMUImportError, match=f"FMU 'bad.fmu': .*{problem}"):
        UnpackedFMU(path)


def test_structurally_broken_model_description(tmp_path):
    """Well-formed XML whose derivative points at a variable that does not exist."""
    text = MINIMAL_MD.format(version="2.0").replace(
        "<ModelVariables/>",
        '<ModelVariables><ScalarVariable name="der(x)" valueReference="1">'
        '<Real derivative="7"/></ScalarVariable></ModelVariables>')
    path = _zip(tmp_path / "dangling.fmu", {"modelDescription.xml": text.encode()})
    with pytest.raises(FMUImportError, match="FMU 'dangling.fmu': malformed "
                                             "modelDescription.xml"):
        UnpackedFMU(path)


@pytest.mark.parametrize("version", ["1.0", "4.0"])
def test_unsupported_fmi_version(tmp_path, version):
    path = _zip(tmp_path / "old.fmu", {"modelDescription.xml": _md(version)})
    with pytest.raises(FMUImportError, match=rf"FMU 'old.fmu': FMI version '{version}' is "
                                             r"not supported; hydrocomp imports FMI 2.0 and "
                                             r"3.0"):
        FMUComponent("old", path)


def test_missing_binary_for_this_platform(tmp_path, oscillator_fmu):
    """The real oscillator FMU with its Linux binary renamed to another platform's."""
    path = tmp_path / "foreign.fmu"
    with zipfile.ZipFile(oscillator_fmu) as source, zipfile.ZipFile(path, "w") as target:
        for info in source.infolist():
            name = info.filename
            if name.startswith("binaries/"):
                name = "binaries/win64/oscillator.dll"
            target.writestr(name, source.read(info))
    with pytest.raises(FMUImportError, match=r"FMU 'foreign.fmu': has no binary for this "
                                             r"platform \(linux64\): expected "
                                             r"binaries/linux64/oscillator.so; it has binaries "
                                             r"for win64"):
        FMUComponent("osc", path)
    with pytest.raises(FMUImportError, match="has no binary for this platform"):
        cosimulate(None, {"osc": path}, [], t_end=1.0, step=0.1)


def test_source_only_fmu(tmp_path, oscillator_fmu):
    path = tmp_path / "source.fmu"
    with zipfile.ZipFile(oscillator_fmu) as source, zipfile.ZipFile(path, "w") as target:
        for info in source.infolist():
            if not info.filename.startswith("binaries/"):
                target.writestr(info.filename, source.read(info))
    with pytest.raises(FMUImportError, match=r"it has no binaries at all \(a source-only "
                                             r"FMU: compile it first\)"):
        FMUComponent("osc", path)


def test_missing_variables_are_named_with_the_candidates(oscillator_fmu):
    with pytest.raises(FMUImportError, match=r"FMU 'osc_2both_\d+.fmu': has no real input "
                                             r"'forse'; did you mean force\?"):
        FMUComponent("osc", oscillator_fmu, hydraulic_ports={"port": ("forse",
                                                                      "sensor.position")})
    with pytest.raises(FMUImportError, match="has no real output 'sensor.pressure'"):
        FMUComponent("osc", oscillator_fmu, hydraulic_ports={"port": ("force",
                                                                      "sensor.pressure")})
    with pytest.raises(FMUImportError, match="has no real input 'osc.torque'"):
        cosimulate(None, {"osc": oscillator_fmu}, [], t_end=1.0, step=0.1,
                   inputs={"osc.osc.torque": 1.0})
    with pytest.raises(FMUImportError, match="has no real variable 'mass.angle'"):
        cosimulate(None, {"osc": oscillator_fmu}, [], t_end=1.0, step=0.1,
                   record=["osc.mass.angle"])
    with pytest.raises(FMUImportError, match="has no real input 'thrust'"):
        cross_check(OscillatorModel(), oscillator_fmu, {"thrust": 1.0}, t_end=1.0)


def test_a_broken_fmu_leaves_no_folder_and_a_good_one_cleans_up(oscillator_fmu):
    unpacked = UnpackedFMU(oscillator_fmu)
    assert unpacked.directory.is_dir()
    assert [s.name for s in unpacked.states] == ["mass.position", "mass.velocity"]
    unpacked.close()
    assert not unpacked.directory.exists()
    component = FMUComponent("osc", oscillator_fmu)
    folder = component.fmu.directory
    assert folder.is_dir()
    component.close()
    assert not folder.exists()


def test_a_corrupt_archive_member_is_an_import_error(tmp_path, oscillator_fmu):
    """One byte of the compressed model description flipped: the CRC check fails."""
    path = tmp_path / "corrupt.fmu"
    with zipfile.ZipFile(oscillator_fmu) as source, \
            zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as target:
        for info in source.infolist():
            target.writestr(info.filename, source.read(info))
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo("modelDescription.xml")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    data[start + info.compress_size // 2] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(FMUImportError, match=r"FMU 'corrupt.fmu': the archive entry "
                                             r"'modelDescription.xml' is corrupt"):
        FMUComponent("osc", path)


def test_a_file_and_a_folder_of_one_name_is_an_import_error(tmp_path):
    path = _zip(tmp_path / "clash.fmu", {"modelDescription.xml": _md(),
                                         "resources": b"a file", "resources/data.txt": b"x"})
    with pytest.raises(FMUImportError, match=r"FMU 'clash.fmu': the archive entry "
                                             r"'resources/data.txt' cannot be unzipped"):
        UnpackedFMU(path)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_two_variables_on_one_value_reference_are_refused(tmp_path, version):
    if version == "2.0":
        variables = ('<ScalarVariable name="u" valueReference="1" causality="input">'
                     '<Real start="0"/></ScalarVariable>'
                     '<ScalarVariable name="y" valueReference="1" causality="output">'
                     '<Real/></ScalarVariable>')
        structure = '<Outputs><Unknown index="2"/></Outputs>'
    else:
        variables = ('<Float64 name="u" valueReference="1" causality="input" start="0"/>'
                     '<Float64 name="y" valueReference="1" causality="output"/>')
        structure = '<Output valueReference="1"/>'
    text = MINIMAL_MD.format(version=version).replace(
        "<ModelVariables/>", f"<ModelVariables>{variables}</ModelVariables>").replace(
        "<ModelStructure/>", f"<ModelStructure>{structure}</ModelStructure>")
    path = _zip(tmp_path / "shared.fmu", {"modelDescription.xml": text.encode()})
    with pytest.raises(FMUImportError, match=r"FMU 'shared.fmu': malformed "
                                             r"modelDescription.xml: the variables 'u' \(input\) "
                                             r"and 'y' \(output\) share the value reference 1"):
        UnpackedFMU(path)


def test_a_binary_that_fails_to_load_leaves_the_working_directory(tmp_path, oscillator_fmu,
                                                                   monkeypatch):
    """FMPy changes into the binary folder to load it; a failed load must not leave the
    process in the (then removed) folder."""
    path = tmp_path / "broken.fmu"
    with zipfile.ZipFile(oscillator_fmu) as source, zipfile.ZipFile(path, "w") as target:
        for info in source.infolist():
            data = b"not a shared library" if info.filename.startswith("binaries/") else \
                source.read(info)
            target.writestr(info.filename, data)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(FMUImportError, match="FMU 'broken.fmu': cannot be loaded"):
        FMUComponent("osc", path)
    assert Path.cwd() == tmp_path
    FMUComponent("osc", oscillator_fmu).close()  # later imports still work
