format: jb-book
root: intro
parts:
  - caption: Reproducing the paper
    chapters:
      - file: notebooks/01_model
  - caption: Appendix
    chapters:
      - file: api
      - file: references
