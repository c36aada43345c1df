"""The study on the robot: ``landmarks-repeat``, a recorded repeat (a ROS bag or an image folder) against a route
map (``landmarks.navigation.route_map``), frame by frame in time order, with its outputs (a CSV, a bag with a
correction topic). The map is taught by ``python -m stages.teach``. Modules are imported by name; this package
imports nothing."""
