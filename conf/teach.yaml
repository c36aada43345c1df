# @package teach
# `python -m stages.teach +method=<m> +aligner=<a> [dataset=...]`: one traversal of a rectified dataset taught as a
# route map, one file a robot loads without Hydra (landmarks.navigation.route_map; docs/robot.md). Not a DVC stage.
# The traversal taught (its index in time order); null: the map traversal of the evaluation pairs.
traversal: null
# The detector's fold (a landmark aligner's): fold 0, as the navigation experiment uses.
fold: 0
# Metres between places where the recording does not say (a folder of images); bags and the synthetic world record
# their own spacing.
place_spacing_m: 1.0
# The map file; null: <results>/<dataset>/route_maps/<method>-<aligner>.routemap.
out: null
