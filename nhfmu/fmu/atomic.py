"""Files written whole or not at all, and archives written the same from the same contents: every
FMU, SSP and container build writes its archive through ``archive`` (``atomic_path``), so that an
interrupted or failed build leaves neither a half-written archive nor a temporary file, an
archive built before stays in place until the new one is complete, and two builds from the same
sources write the same bytes (a rebuild can be told from a change by its hash)."""

from __future__ import annotations

import hashlib
import os
import re
import secrets
import stat
import time
import uuid
import zipfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from ..errors import BuildError

#: zip's first representable time, 1980-01-01 00:00:00 UTC
ZIP_EPOCH = 315532800
#: what every member of an archive is stored as: a regular file readable by all (0644); a folder
#: (a name ending in "/") 0755
MEMBER_MODE = stat.S_IFREG | 0o644
FOLDER_MODE = stat.S_IFDIR | 0o755
_MSDOS_FOLDER = 0x10


@contextmanager
def atomic_path(target: str | Path) -> Iterator[Path]:
    """A temporary path beside ``target`` for the caller to write; renamed onto ``target`` when
    the block ends normally, removed when it ends by any exception (an interrupt too). Beside it,
    on the same file system, so that the rename is atomic."""
    target = Path(target)
    part = target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}.part")
    try:
        yield part
        os.replace(part, target)
    except BaseException:
        part.unlink(missing_ok=True)
        raise


def source_date_epoch() -> int | None:
    """SOURCE_DATE_EPOCH (the reproducible-builds convention: the sources' time in seconds since
    1970, UTC), or None where it is not set."""
    text = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    if not text:
        return None
    if not text.isdigit():
        raise BuildError(
            f"SOURCE_DATE_EPOCH = {text!r} is invalid: allowed a whole number of seconds >= 0"
        )
    return int(text)


def archive_time() -> tuple[int, int, int, int, int, int]:
    """The time every member of an archive carries: SOURCE_DATE_EPOCH where it is set, else zip's
    first time; never before zip's first, and even seconds (zip stores two-second steps)."""
    seconds = source_date_epoch()
    seconds = ZIP_EPOCH if seconds is None else max(seconds, ZIP_EPOCH)
    return time.gmtime(seconds // 2 * 2)[:6]


def reproducible_description(text: bytes) -> bytes:
    """A modelDescription's ``generationDateAndTime`` (the build's clock, as pythonfmu writes it)
    as SOURCE_DATE_EPOCH's time, or none (the attribute is optional) where that is not set."""
    seconds = source_date_epoch()
    pattern = rb' generationDateAndTime="[^"]*"'
    if seconds is None:
        return re.sub(pattern, b"", text, count=1)
    stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(seconds)).encode()
    return re.sub(pattern, b' generationDateAndTime="' + stamp + b'"', text, count=1)


def with_contents_guid(
    members: Mapping[str, bytes], guid: str | None, kind: str
) -> dict[str, bytes]:
    """``members`` {archive name: bytes} with the GUID ``guid`` (a random one of the tool that
    wrote them: pythonfmu's, fmpy's container's) replaced wherever it occurs by one of the
    contents, so that the same sources build the same archive and other sources another GUID
    (none to replace: ``members`` as they are)."""
    if not guid:
        return dict(members)
    old = guid.encode()
    digest = hashlib.sha256(kind.encode())
    for name in sorted(members):
        digest.update(
            name.encode() + b"\0" + hashlib.sha256(members[name].replace(old, b"")).digest()
        )
    new = (
        "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"nhfmu:{kind}:{digest.hexdigest()}")) + "}"
    ).encode()
    bare_old, bare_new = old.strip(b"{}"), new.strip(b"{}")
    return {name: data.replace(bare_old, bare_new) for name, data in members.items()}


class ReproducibleZipFile(zipfile.ZipFile):
    """A deflated zip archive for writing whose members carry nothing of the build but their
    names and bytes: each the same time (``archive_time``), mode 0644, Unix as the system that
    made it, in the order written."""

    def __init__(self, path: str | Path):
        self._date_time = archive_time()  # first: a refused SOURCE_DATE_EPOCH opens no file
        super().__init__(path, "w", zipfile.ZIP_DEFLATED)

    def writestr(self, zinfo_or_arcname, data, compress_type=None, compresslevel=None):
        name = getattr(zinfo_or_arcname, "filename", zinfo_or_arcname)
        info = zipfile.ZipInfo(name, date_time=self._date_time)
        info.create_system = 3  # Unix: the mode below is what the external attributes mean
        folder = name.endswith("/")
        info.external_attr = (FOLDER_MODE << 16 | _MSDOS_FOLDER) if folder else MEMBER_MODE << 16
        info.compress_type = zipfile.ZIP_STORED if folder else zipfile.ZIP_DEFLATED
        super().writestr(info, data)

    def write(self, filename, arcname=None, compress_type=None, compresslevel=None):
        self.writestr(arcname or Path(filename).name, Path(filename).read_bytes())


@contextmanager
def archive(target: str | Path) -> Iterator[ReproducibleZipFile]:
    """A ``ReproducibleZipFile`` written at an ``atomic_path`` of ``target``."""
    with atomic_path(target) as part, ReproducibleZipFile(part) as z:
        yield z


__all__ = [
    "FOLDER_MODE",
    "MEMBER_MODE",
    "ReproducibleZipFile",
    "archive",
    "archive_time",
    "atomic_path",
    "reproducible_description",
    "source_date_epoch",
    "with_contents_guid",
]
