"""Test and benchmark support, kept out of the installed package (setup.py lists only
oval_ros and sim_bridge): the seeded input fuzzer, the node graph under fuzz, the SIGINT
storm and analytic depth scenes. Imported by test/ (conftest puts the repository root on
sys.path) and by benchmarks/ (which put it there themselves); nothing installed imports it.
"""
