"""params.yaml from conf/: ``python -m stages.params`` writes it (what ``dvc exp run`` does before an experiment),
after conf/roster.yaml and conf/study.yaml, which it generates from the group folders' files and their roles;
``python -m stages.params --check`` (dvc.yaml's check_params) exits 2 with one line when it is stale.

After an edit to conf/, run ``python -m stages.params`` before ``dvc repro`` and commit both: params.yaml is how
DVC sees conf/ (which stages a change re-runs, ``dvc params diff``, ``dvc exp show``); the stages read conf/.
"""

from __future__ import annotations

import argparse
import sys

from landmarks.artifacts.atomic import write_text_atomic
from stages.cli import StageError
from stages.roster import PARAMS_FILE, composed_params, generated_conf, params_staleness


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m stages.params", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check that params.yaml is conf/'s composition")
    if parser.parse_args().check:
        problem = params_staleness()
        if problem:
            print(f"error: {problem}", file=sys.stderr)
            sys.exit(2)
        print("params.yaml is conf/'s composition")
        return
    try:
        files = generated_conf()
    except StageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    for path, text in files.items():
        write_text_atomic(path, text)
    write_text_atomic(PARAMS_FILE, composed_params())
    print(f"params.yaml <- conf/ ({PARAMS_FILE})")


if __name__ == "__main__":
    main()
