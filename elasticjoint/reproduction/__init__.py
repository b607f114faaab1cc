"""The report's experiments reproduced, and the documents generated from the runs.

* :mod:`~elasticjoint.reproduction.run`: :func:`reproduce`, the pipeline of ``elasticjoint reproduce``.
* :mod:`~elasticjoint.reproduction.document`: docs/REPRODUCTION.md, the report's claims beside the results.
* :mod:`~elasticjoint.reproduction.campaigns`: docs/CAMPAIGNS.md from the documented campaigns.
"""

from __future__ import annotations

from .campaigns import write_campaign_docs
from .document import render_reproduction, write_reproduction
from .run import reproduce

__all__ = ["reproduce", "render_reproduction", "write_reproduction", "write_campaign_docs"]
