"""The studies behind the results page: each a pure function of loaded artifacts, run by a stage of its own
(``stages.<name>``, ``conf/studies/<name>.yaml``), writing ``<results>/<dataset>/studies/<name>.{json,md}``."""
