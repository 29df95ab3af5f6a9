"""tlharl: Transfer Learning Heuristically Accelerated Reinforcement Learning.

A reference implementation of Bianchi et al., "Transfer Learning
Heuristically Accelerated Algorithm: a Case Study with Real Robots"
(J. Intell. Robot. Syst., 2017): tabular Q-learning, Q(λ), HAQL, HAQ(λ),
case-based transfer (TLHAQL, TLHAQ(λ)), the paper's four domains and its
experiments. Importing the package registers its Gymnasium environments.
"""

from tlharl.envs.registration import register_envs

__version__ = "0.1.0"

register_envs()

__all__ = ["__version__", "register_envs"]
