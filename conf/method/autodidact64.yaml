# Autodidact: structure from appearance change between two visits of a place, 64 colours (study 3.1.1).
# Every other setting is autodidact32.yaml's, inherited.
defaults:
  - autodidact32
  - _self_
name: autodidact64
role: study
label: A64
impl:
  colours: 64
