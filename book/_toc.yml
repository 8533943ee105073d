format: jb-book
root: intro
parts:
  - caption: Reproducing the paper
    chapters:
      - file: notebooks/01_model
      - file: notebooks/05_controller
  - caption: Appendix
    chapters:
      - file: api
      - file: references
