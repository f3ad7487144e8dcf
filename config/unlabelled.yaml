# The engine for an RGB-D stream without labels of a scene where nothing moves (a TUM
# sequence, a robot's camera in a static room): the geometry detector (config/memory.yaml's
# detector section), and Algorithm 4 without its dynamic mode. Every detection of the geometry
# detector is "object", so dynamic re-ID would take any look-alike elsewhere for a moved object,
# and the holes of real depth (black screens, glass) make static objects look gone: on the TUM
# desk this moved boxes by metres between revisits (README, Results). Every other key keeps
# config/memory.yaml's value.
dynamic_mode: false
detector:
  type: geometry
