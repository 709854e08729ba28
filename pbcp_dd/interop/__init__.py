"""Adapters to other planning toolkits (after model/: they read models only).

:mod:`pbcp_dd.interop.pomdp_py` builds `pomdp_py.POMDP` problems; pomdp-py is imported only
when it is used (the ``interop`` extra).
"""
