"""The digest of a folder's files (the detector_digest stage's): a module of its own, so that no other stage's code
digest holds it."""

from __future__ import annotations

from pathlib import Path

from landmarks.artifacts.code_digest import digest_files


def folder_digest(folder: Path) -> str | None:
    """:func:`~landmarks.artifacts.code_digest.digest_files` of every file under ``folder``, paths taken from it;
    None where there is no folder."""
    folder = Path(folder)
    if not folder.is_dir():
        return None
    return digest_files([p for p in folder.rglob("*") if p.is_file()], folder)
