format: jb-book
root: intro
parts:
  - caption: The reproduction
    chapters:
      - file: ledger
  - caption: Reproducing the paper
    chapters:
      - file: notebooks/01_model
      - file: notebooks/01a_model_fit
      - file: notebooks/02_decoupling
      - file: notebooks/03_hankel
      - file: notebooks/04_reduction
      - file: notebooks/05_controller
      - file: notebooks/06_sensor_sets
  - caption: Beyond the paper
    chapters:
      - file: notebooks/07_open_loop
      - file: notebooks/08_modal_truncation
      - file: notebooks/09_robustness
      - file: notebooks/10_time_domain
      - file: notebooks/11_best_sensors
      - file: notebooks/12_model_sensitivity
      - file: notebooks/13_scale
      - file: notebooks/14_controller_comparison
      - file: notebooks/15_reduction_for_control
  - caption: Using the study
    chapters:
      - file: results
      - file: parameters
      - file: use_elsewhere
  - caption: Appendix
    chapters:
      - file: notebooks/98_numerical_health
      - file: performance
      - file: api
        sections:
          - file: api/model
          - file: api/reduction
          - file: api/control
          - file: api/beyond
          - file: api/numerics
          - file: api/study
      - file: references
