"""The chapter's evaluators: ``pvp.collection`` (Fig 5.7), ``pvp.placing`` (Table 5.1),
``pvp.data_efficiency`` (Fig 5.8)."""
