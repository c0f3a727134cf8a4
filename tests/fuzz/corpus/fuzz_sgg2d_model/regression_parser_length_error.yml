%YAML:1.0
---
sgflow_format: sgflow-s  gg2d-rtrees
version: 1
features:e
r2 t6es: 2
relations:
   - none
   - on
   - next_to
   - in
   - under
provenance: sgflow train sgg2d --episodes 3 --actions 3 --views 8 --width 160 --height 120 --seed 1 --trees 2 --depth 3; 1306 pairs from 88 frames
model:
   format: 3
   is_classifier: 1
   var_all: 27
   var_count: 26
   ord_var_count: 26
   cat_var_count: 1
   training_params:
      use_trees: 2
   trees:
      -
         nodes:
            -
               depth: 0
               value: 1.
               norm_class_idx: 1
               splits:
                  - { var:21, quality:2.9605053710937500e+03,
                      le:-8.3613879978656769e-03 }
            -
               depth: 1
               value: 1.
               norm_class_idx: 1
               :plits:
                  - { var:16, quality:3.4421096191406250e+03,
                      le:3.1411007046699524e-02 }
            -
               depth: 2
               value: 4.
               norm_cl dept(: 1
               value: 2.
               norm_class_idx: 2
              splits:
                  - { var:4, quality:2.2829921875000000e+03,
                      le:6.4125627279281616e-02 }
            -
               dep            norm_class_idx: 3
            -
               depth: 3
               value: 1.
               norm_class_idx: 1
