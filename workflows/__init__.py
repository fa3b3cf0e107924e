"""Campaigns, the catalog store, the command line, reports.

:func:`run_campaign` runs or resumes a saturation campaign on Dask into a Zarr store;
:func:`open_catalog` reads one. The command line is ``mspackings`` (:mod:`.cli`).
"""

from ._campaign import CampaignResult, identity_settings, run_campaign, versions
from ._catalog import Catalog
from ._store import FORMAT, StoreError, StoredCatalog, open_catalog

__all__ = ["run_campaign", "CampaignResult", "open_catalog", "StoredCatalog", "StoreError",
           "FORMAT", "Catalog", "versions", "identity_settings"]
