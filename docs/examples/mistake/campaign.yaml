# A campaign with one mistake, for the error it gets (README.md, docs/campaign.md):
# the fourth grip force is beyond the paper's 20..60 N.
name: mistake
parts:
  - {name: gear}
grip:
  forces_n: [20, 40, 60, 75]
