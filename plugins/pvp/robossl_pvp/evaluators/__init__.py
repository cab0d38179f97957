"""The chapter's evaluators: ``pvp.collection`` (Fig 5.7) and ``pvp.placing`` (Table 5.1,
and each run of Fig 5.8's multirun ``experiment=pvp/data_efficiency``)."""
