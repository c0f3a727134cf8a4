%YAML:1.0
---
sgflow_format: sgflow-sgg2d-rtrees
version: 1
features: 26
trees: 2
relatišns:
   - none
   - on
   - next_to
   - in
   - under
provenance: sgflow train sgg2d --episodes 3 --actions 3 --views 8 --width 160 --height 120 --seed 1 --trees 2 --depth 3; 1306 pairs from 88 frames
model:
   format: 2
   is_classifier: 1
   var_all: 27
   var_count: 26
   ord_var_count: 26
   cat_var_count: 1
   training_params:
      use_surrogates: 0
      max_categories: 10
      regression_accuracy: 0.
      max_depth: 3
      min_sample_count: 3
      cross_validation_folds: 0
      priors: !!opencv-matrix
         rows: 1
         cols: 5
         dt: d
         data: [ 1.3408624229979467e+00, 2.1766666666666666e+02,
             4.6642857142857146e+00, 3.2649999999999999e+01,
             2.1766666666666666e+02 ]
      nactive_vars: 0
   global_var_idx: 1
   var_idx: [ 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16,
       17, 18, 19, 20, 21, 22, 23, 24, 25 ]
   var_type: [ 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
       0, 0, 0, 0, 0, 0, 0, 1 ]
   cat_ofs: [ 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
       0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
       0, 0, 0, 0, 0, 0, 0, 0, 0, 0 ]
   class_labels: [ 0, 1, 2, 3, 4 ]
   missing_subst: [ 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0. ]
   oob_error: 0.
   ntrees: 2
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
               splits:
                  - { var:16, quality:3.4421096191406250e+03,
                      le:3.1411007046699524e-02 }
            -
               depth: 2
               value: 4.
               norm_class_idx: 4
               splits:
                  - { var:12, quality:1.5665742187500000e+03,
                      le:-4.4626172631978989e-02 }
            -
               depth: 3
               value: 4.
               norm_class_idx: 4
            -
               depth: 3
               value: 0.
               norm_class_idx: 0
            -
               depth: 2
               value: 1.
               norm_class_idx: 1
            -
               depth: 1
               value: 2.
               norm_class_idx: 2
               splits:
                  - { var:4, quality:2.2829921875000000e+03,
                      le:6.4125627279281616e-02 }
            -
               depth: 2
               value: 2.
               norm_class_idx: 2
               splits:
                  - { var:19, quality:2.2939521484375000e+03,
                      le:8.4995031356811523e-02 }
            -
               depth: 3
               value: 2.
               norm_class_idx: 2
            -
               depth: 3
               value: 0.
               norm_class_idx: 0
            -
               depth: 2
               value: 3.
               norm_class_idx: 3
               splits:
                  - { var:20, quality:1.0261428222656250e+03,
                      le:-5.8486033231019974e-03 }
            -
               depth: 3
               value: 3.
               norm_class_idx: 3
            -
               depth: 3
               value: 2.
               norm_class_idx: 2
      -
         nodes:
            -
               depth: 0
               value: 0.
               norm_class_idx: 0
               splits:
                  - { var:16, quality:2.4898686523437500e+03,
                      le:-5.0411000847816467e-02 }
            -
               depth: 1
               value: 4.
               norm_class_idx: 4
            -
               depth: 1
               value: 0.
               norm_class_idx: 0
               splits:
                  - { var:6, quality:2.2553891601562500e+03,
                      le:7.3722228407859802e-02 }
            -
               depth: 2
               value: 0.
               norm_class_idx: 0
               splits:
                  - { var:10, quality:1.4935142822265625e+03,
                      le:1.3787223398685455e-01 }
            -
               depth: 3
               value: 2.
               norm_class_idx: 2
            -
               depth: 3
               value: 0.
               norm_class_idx: 0
            -
               depth: 2
               value: 3.
               norm_class_idx: 3
               splits:
                  - { var:16, quality:1.9952340087890625e+03,
                      le:3.1621951609849930e-02 }
            -
               depth: 3
               value: 3.
               norm_class_idx: 3
            -
               depth: 3
               value: 1.
               norm_class_idx: 1
