# @package results_page
# `python -m stages.results_page`: the results page and the README's answer, from every dataset of
# pipeline.datasets' scores, statistics and studies (landmarks.evaluate.results_page). The page and its facts are
# committed (DVC outputs kept out of the cache), so the README's answer can be checked against them on a clean clone.
markdown: docs/results.md
facts: docs/results.json
readme: README.md
