%YAML:1.0
---‹~gflow_format: sgflow-sgg2d-rtrees
ver--16h 3; 1306 pairsm 88 frames
model:
   fr_all: 27
   var_count: 26
   ord_var_ 27
   var_count: 26
   ord_var_count: 26
   cat_var_count: 1
   training_params:
      u