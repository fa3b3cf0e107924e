"""Write a saturated campaign's states as a reference file for the exploration tests.

    mspackings campaign STORE --n 5 --width 2.65          # seed 0, run until saturated
    python tests/data/saturated_reference.py STORE tests/data/n5_w2.65_saturated_campaign.npz

Keys: ``positions`` (S, n, 2), ``rattlers`` (S, n), ``eigenvalues`` (S, 2n, NaN-padded),
``count`` and ``first_trial`` (S,) and ``trials`` (the trials done). The N = 4 file was written
the same way from the README's default campaign (seed 0, 73,580 trials).
"""

import sys

import numpy as np

from mspackings.workflows import open_catalog


def main(store: str, out: str) -> None:
    cat = open_catalog(store)
    if not cat.attrs["saturated"]:
        raise SystemExit(f"{store}: the campaign is not saturated")
    st = cat.states
    np.savez_compressed(out, positions=st["positions"], rattlers=st["rattlers"],
                        eigenvalues=st["eigenvalues"], count=st["count"],
                        first_trial=st["first_trial"], trials=np.int64(cat.attrs["trials_done"]))
    print(f"{out}: {len(st['count'])} states, {cat.attrs['trials_done']} trials, newest state "
          f"first seen at trial {cat.attrs['last_new_trial']}")


if __name__ == "__main__":
    main(*sys.argv[1:])
