"""The CAN FD variant of a service config, for the HIL scenario (yaml only: it runs in the VM).

    python3 tests/hil/fd_config.py SERVICE.yaml OUT.yaml

OUT.yaml is SERVICE.yaml with ``outputs.fd`` and ``bus.fd`` true and its file paths made
absolute (they are relative to the file that names them).
"""

import sys
from pathlib import Path

import yaml


def fd_config(src: Path, dst: Path) -> None:
    doc = yaml.safe_load(src.read_text())
    base = src.resolve().parent

    def absolute(p: str) -> str:
        return str((base / p).resolve())

    for key in ("vehicle", "observer"):
        doc[key] = absolute(doc[key])
    for entry in doc["inputs"]["dbc"]:
        entry["path"] = absolute(entry["path"])
    doc["outputs"]["dbc"] = absolute(doc["outputs"]["dbc"])
    doc["outputs"]["fd"] = True
    doc.setdefault("bus", {})["fd"] = True
    dst.write_text(yaml.safe_dump(doc, sort_keys=False))


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    fd_config(Path(sys.argv[1]), Path(sys.argv[2]))
