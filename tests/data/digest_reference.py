"""Write a campaign store's reference for ``tests/test_digest.py``.

    python tests/data/digest_reference.py STORE NAME     # writes tests/data/digest_NAME.npz

STORE is the campaign of ``test_digest.run_reference_campaign(tmp_path, client, NAME)`` (seed
0; NAME is ``n4-4000``, ``n7-1000``, ``n4-None`` or ``n7-20000``). Keys: ``digest`` (the sha256
of the store's discrete content, ``test_digest.discrete_digest``), and the floating-point
columns ``positions``, ``eigenvalues``, ``spread`` (per state), ``distance`` (per trial), with
``rattlers`` (per state), which the tolerances need.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from test_digest import discrete_digest  # noqa: E402

from mspackings.workflows import open_catalog  # noqa: E402


def main(store: str, name: str) -> None:
    cat = open_catalog(store)
    st = cat.states
    out = Path(__file__).parent / f"digest_{name}.npz"
    np.savez_compressed(out, digest=np.str_(discrete_digest(cat)), positions=st["positions"],
                        eigenvalues=st["eigenvalues"], spread=st["spread"],
                        rattlers=st["rattlers"], distance=cat.trials["distance"])
    print(f"{out}: {len(st['count'])} states, {cat.attrs['trials_done']} trials")


if __name__ == "__main__":
    main(*sys.argv[1:])
