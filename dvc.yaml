# The pipeline. Values come from conf/ (Hydra): each stage lists the config files it reads as `params`, so a change
# to one file re-runs exactly the stages that read it. The sweep (datasets, methods, aligners) and the results
# layout come from conf/pipeline.yaml, the same file the stages read: no path or value is written twice.
vars:
  - conf/pipeline.yaml

stages:
  rectify:
    foreach: ${datasets}
    do:
      cmd: python -m stages.rectify dataset=${item}
      deps:
        - src/landmarks/data
        - stages/rectify.py
        - stages/common.py
      params:
        - conf/dataset/${item}.yaml:
        - conf/rectify.yaml:
        - conf/config.yaml:
            - n_jobs
      outs:
        - ${results}/${item}/${layout.rectified}

  align_baseline:
    foreach: ${datasets}
    do:
      cmd: python -m stages.align dataset=${item} +method=${baseline.method} +aligner=${baseline.aligner}
      deps:
        - ${results}/${item}/${layout.rectified}
        - src/landmarks/align/base.py
        - src/landmarks/align/voting.py
        - src/landmarks/align/${baseline.aligner}.py
        - stages/align.py
      params:
        - conf/aligner/${baseline.aligner}.yaml:
        - conf/rectify.yaml:
            - reference_width
      outs:
        - ${results}/${item}/${layout.alignment}/${baseline.method}-${baseline.aligner}.csv

  score:
    foreach: ${datasets}
    do:
      cmd: python -m stages.score dataset=${item}
      deps:
        - ${results}/${item}/${layout.alignment}
        - src/landmarks/evaluate/errors.py
        - stages/score.py
      params:
        - conf/score.yaml:
      metrics:
        - ${results}/${item}/${layout.scores}:
            cache: false
      plots:
        - ${results}/${item}/cdf.csv:
            cache: false
            template: cdf_by_combination
            x: error_px
            y: cdf
            title: Error CDF per combination

  report:
    foreach: ${datasets}
    do:
      cmd: python -m stages.report dataset=${item}
      deps:
        - ${results}/${item}/${layout.scores}
        - ${results}/${item}/${layout.alignment}
        - src/landmarks/evaluate
        - stages/report.py
      params:
        - conf/score.yaml:
      outs:
        - ${results}/${item}/${layout.report}
        - ${results}/${item}/report.html
        - ${results}/${item}/stats.json
        - ${results}/${item}/${layout.figures}
