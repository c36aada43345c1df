"""The one hash of a component's settings: what an alignment CSV records of the aligner that made it, what a report
records of the whole configuration, what a taught map will record of its aligner."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping


def settings_hash(settings: Mapping) -> str:
    """sha256 of ``settings`` (plain JSON values: a resolved config's container) as canonical JSON, keys sorted;
    the first 12 hex digits. The same settings give the same hash on every machine; any changed value another."""
    text = json.dumps(settings, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:12]
