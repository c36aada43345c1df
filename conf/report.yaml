# @package report
# The failure viewer (report.html, figures/failures/): per representative, the pairs with the largest errors and a
# sample of typical ones (between the error quartiles; `seed` picks the sample).
viewer:
  largest: 4
  typical: 4
  seed: 0
