# @package navigate
# Closed-loop teach-and-repeat simulation (stages/navigate.py); filled in by the navigation work.
{}
