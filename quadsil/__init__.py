"""quadsil: a ROS 2 software-in-the-loop bench for quadrotor controllers under colored noise.

Two layers: ``quadsil.contract`` is what every node imports (topics, frames, parameter
specs, wire format, ROS helpers, signals); ``quadsil.orchestration`` runs scenarios and
campaigns on top of the node packages (quad_plant, quad_controllers, noise_injector,
metrics_recorder). Imports point one way: nodes use the contract, the orchestration
uses the nodes, and nothing points back (tests/test_layers.py).
"""

__version__ = "0.1.0"
