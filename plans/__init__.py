"""The folding domain: plans recorded per garment class, their proposal on new garments, the
checks that judge a proposal, the dialogue between the tree and its operator, and the
simulated operators that speak it.

It sits below the tree's leaves and the headset bridge (``skeleton`` <- ``baxter`` <- ``plans``
<- ``behaviours`` <- ``vr_bridge`` <- ``trees``), so that both can use plans, proposals and
operator models without importing upwards. The example plans (``*.json``) live in this folder
too and are installed with it.
"""
