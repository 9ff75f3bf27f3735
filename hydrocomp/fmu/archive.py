"""Safe extraction of an FMU archive: no entry may land outside the extraction folder.

Refused: absolute paths, ``..`` components, symbolic links, device files and archives that
expand beyond a size limit (see `extract_fmu`).
"""

from __future__ import annotations

import os
import shutil
import stat
import zipfile
import zlib
from pathlib import Path, PurePosixPath

from ..errors import HydrocompError

__all__ = ["FMUImportError", "extract_fmu"]


class FMUImportError(HydrocompError):
    """An FMU cannot be imported: hostile or broken archive, unsupported FMI version,
    malformed model description, missing binary or variable. The message names the FMU."""


def _is_symlink(info: zipfile.ZipInfo) -> bool:
    mode = info.external_attr >> 16
    return stat.S_ISLNK(mode)


def _entry_problem(name: str) -> str | None:
    """Why a zip entry name would land outside the extraction folder, or None."""
    if not name:
        return "has an empty name"
    if "\x00" in name:
        return "has a NUL character in its name"
    text = name.replace("\\", "/")
    if text.startswith("/") or (len(text) > 1 and text[1] == ":"):
        return "has an absolute path"
    if ".." in PurePosixPath(text).parts:
        return "climbs out of the FMU with '..'"
    return None


def extract_fmu(path: str | os.PathLike[str], directory: str | os.PathLike[str],
                *, max_bytes: int = 2**31) -> None:
    """Unzip the FMU `path` into `directory`, refusing anything that would land outside it.

    Rejected: absolute paths, ``..`` components, symbolic links (in the entries' external
    attributes), device files, and archives expanding to more than `max_bytes`.

    Raises:
        FMUImportError: naming the FMU and the offending entry.
    """
    label = Path(path).name
    root = Path(directory).resolve()
    try:
        archive = zipfile.ZipFile(path)
    except FileNotFoundError:
        raise FMUImportError(f"FMU {str(path)!r} does not exist") from None
    except (zipfile.BadZipFile, OSError) as error:
        raise FMUImportError(f"FMU {label!r} is not a valid zip archive ({error})") from None
    with archive:
        infos = archive.infolist()
        total = sum(info.file_size for info in infos)
        if total > max_bytes:
            raise FMUImportError(
                f"FMU {label!r} would expand to {total} bytes, more than the limit of "
                f"{max_bytes}; refusing to unzip it")
        for info in infos:
            problem = _entry_problem(info.filename)
            if problem is None and _is_symlink(info):
                problem = "is a symbolic link"
            kind = stat.S_IFMT(info.external_attr >> 16)  # 0: no type recorded
            if problem is None and kind not in (0, stat.S_IFREG, stat.S_IFDIR):
                problem = "is not a regular file or folder"
            if problem is None:
                target = (root / info.filename).resolve()
                if target != root and root not in target.parents:
                    problem = "would be written outside the extraction folder"
            if problem is not None:
                raise FMUImportError(
                    f"FMU {label!r}: the archive entry {info.filename!r} {problem}; "
                    f"refusing to unzip it")
        for info in infos:
            target = root / info.filename
            try:
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                with archive.open(info) as source, open(target, "wb") as sink:
                    shutil.copyfileobj(source, sink)
            except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError) as error:
                raise FMUImportError(
                    f"FMU {label!r}: the archive entry {info.filename!r} is corrupt "
                    f"({type(error).__name__}: {error}); refusing to import it") from None
            except OSError as error:
                # a file and a folder of the same name, or a name the file system refuses
                raise FMUImportError(
                    f"FMU {label!r}: the archive entry {info.filename!r} cannot be unzipped "
                    f"({error.strerror or error}); a file and a folder of the same name?"
                ) from None
