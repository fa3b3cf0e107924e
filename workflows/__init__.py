"""Campaigns, the catalog store, the command line, reports.

:func:`run_campaign` runs or resumes a saturation campaign on Dask into a Zarr store;
:func:`run_exploration` enumerates a scene's states by the hard-disk vertex walk into one;
:func:`open_catalog` reads one; :func:`import_measured` builds one from tracked
positions and :func:`export_packings` writes a simulated one in that file format. The command line is ``mspackings`` (:mod:`.cli`).
"""

from ._campaign import CampaignResult, run_campaign
from ._provenance import identity_settings, versions
from ._catalog import Catalog
from ._explore import ExploreResult, run_exploration
from ._experiment import ImportResult, export_packings, import_measured, read_packings
from ._reader import StoreError, StoredCatalog, open_catalog
from ._schema import FORMAT

__all__ = ["run_campaign", "run_exploration", "ExploreResult", "CampaignResult", "open_catalog", "StoredCatalog", "StoreError",
           "FORMAT", "Catalog", "versions", "identity_settings",
           "import_measured", "export_packings", "read_packings", "ImportResult"]
