format: jb-book
root: intro
parts:
  - caption: The reproduction
    chapters:
      - file: notebooks/99_ledger
  - caption: Reproducing the paper
    chapters:
      - file: notebooks/01_model
      - file: notebooks/02_decoupling
      - file: notebooks/03_hankel
      - file: notebooks/04_reduction
      - file: notebooks/05_controller
      - file: notebooks/06_sensor_sets
  - caption: Beyond the paper
    chapters:
      - file: notebooks/07_open_loop
  - caption: Appendix
    chapters:
      - file: notebooks/98_numerical_health
      - file: api
      - file: references
