"""Every compiled kernel of coopmj (numba), on the ground floor: nothing here imports the
rest of the package.

- :mod:`.law`: laws (13)-(14) / (20)-(21) under (18)-(19), with every option, robot by
  robot on complex-lifted values (the code every run evaluates);
- :mod:`.reference`: the reference (8) and its derivatives;
- :mod:`.history`: the delayed broadcasts of (20)-(21);
- :mod:`.network`: the network model's message delivery;
- :mod:`.mujoco_loop`: the MuJoCo plant's control period and block loop (``mj_step``
  through MuJoCo's C API);
- :mod:`.ideal`: the ideal plant's closed-loop right-hand side and its DOP853 integrator;
- :mod:`.pairwise`: the formation error (22) of many robots;
- :mod:`.layout`, :mod:`.loop_layout`, :mod:`.records`: the buffers' columns and the
  records the kernels take (plain numpy, no numba: a run whose loop was compiled ahead of
  time imports only these).

One digest of this folder (:data:`DIGEST`) keys numba's on-disk cache
(:func:`.jit.kernel`) and the module compiled ahead of time (:mod:`coopmj.aot`): numba
keys a cache entry on the defining file only, so a kernel that calls a kernel of another
file would otherwise keep the old callee after an edit. Keyed on the folder, any edit of
any kernel file starts a fresh cache, with nothing to record by hand.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["DIGEST", "FOLDER", "sources_digest"]

FOLDER = Path(__file__).resolve().parent
"""This package's folder."""


def sources_digest(folder: Path = FOLDER) -> str:
    """SHA-256 over the ``*.py`` files of ``folder``, by name (line endings normalised, so a
    checkout with CRLF endings hashes the same)."""
    digest = hashlib.sha256()
    for path in sorted(Path(folder).glob("*.py")):
        digest.update(path.name.encode() + b"\0")
        digest.update(path.read_bytes().replace(b"\r\n", b"\n") + b"\0")
    return digest.hexdigest()


DIGEST = sources_digest()
"""The digest of the kernels' sources as they are now."""
