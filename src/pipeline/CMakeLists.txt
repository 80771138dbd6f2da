# Module pipeline: `vggt-slam reconstruct` (docs/pipeline.md): input listing,
# submap assembly, the VGGT and simulator predictors, the per-submap cache,
# orchestration and the report; the SALAD and PE-Core adapters (the one place
# where nn meets the frontend interfaces, beside the VGGT one), `query` and the
# `simulate` driver that feeds the simulator to the back end.
vggt_slam_add_library(pipeline
  SOURCES
    image_input.cc
    frame_source.cc
    submap_assembler.cc
    cache.cc
    vggt_submap_predictor.cc
    sim_predictor.cc
    keyframe_store.cc
    loop_closer.cc
    run_plan.cc
    stages.cc
    batch.cc
    reconstruct.cc
    report.cc
    options_json.cc
    model_files.cc
    salad_descriptor_extractor.cc
    image_retrieval.cc
    simulate.cc
    match_plot.cc
    float_matrix_tensor.cc
    keyframe_embeddings.cc
    query.cc
    keyframe_geometry.cc
    object_lifting.cc
    detect.cc
    sam3_segmenter.cc
  PUBLIC_DEPS
    vggt_slam::backend
    vggt_slam::eval
    vggt_slam::frontend
    vggt_slam::io
    vggt_slam::nn
    vggt_slam::objects
    vggt_slam::sim
    vggt_slam::util
  PRIVATE_DEPS
    nlohmann_json::nlohmann_json
    opencv_imgproc
    OpenSSL::Crypto)

vggt_slam_add_test(pipeline_image_input_test SOURCES image_input_test.cc
  DEPS vggt_slam::pipeline LABELS unit)
vggt_slam_add_test(pipeline_frame_source_test SOURCES frame_source_test.cc
  DEPS vggt_slam::pipeline vggt_slam::io LABELS unit)
vggt_slam_add_test(pipeline_submap_assembler_test SOURCES submap_assembler_test.cc
  DEPS vggt_slam::pipeline LABELS unit)
vggt_slam_add_test(pipeline_cache_test SOURCES cache_test.cc
  DEPS vggt_slam::pipeline nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(pipeline_report_test SOURCES report_test.cc
  DEPS vggt_slam::pipeline nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(pipeline_sim_predictor_test SOURCES sim_predictor_test.cc
  DEPS vggt_slam::pipeline opencv_imgcodecs LABELS unit)
vggt_slam_add_test(pipeline_vggt_submap_predictor_test
  SOURCES vggt_submap_predictor_test.cc
  DEPS vggt_slam::pipeline LABELS parity)
vggt_slam_add_test(pipeline_reconstruct_test SOURCES reconstruct_test.cc
  DEPS vggt_slam::pipeline nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(pipeline_match_plot_test SOURCES match_plot_test.cc
  DEPS vggt_slam::pipeline LABELS unit)
vggt_slam_add_test(pipeline_image_retrieval_test SOURCES image_retrieval_test.cc
  DEPS vggt_slam::pipeline nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(pipeline_salad_descriptor_extractor_test
  SOURCES salad_descriptor_extractor_test.cc
  DEPS vggt_slam::pipeline vggt_slam::io LABELS parity)
vggt_slam_add_test(pipeline_simulate_test SOURCES simulate_test.cc
  DEPS vggt_slam::pipeline nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(pipeline_options_json_test SOURCES options_json_test.cc
  DEPS vggt_slam::pipeline nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(pipeline_model_files_test SOURCES model_files_test.cc
  DEPS vggt_slam::pipeline LABELS unit)
vggt_slam_add_test(pipeline_keyframe_store_test SOURCES keyframe_store_test.cc
  DEPS vggt_slam::pipeline LABELS unit)
vggt_slam_add_test(pipeline_loop_closer_test SOURCES loop_closer_test.cc
  DEPS vggt_slam::pipeline nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(pipeline_keyframe_embeddings_test
  SOURCES keyframe_embeddings_test.cc
  DEPS vggt_slam::pipeline vggt_slam::io LABELS unit)
vggt_slam_add_test(pipeline_query_test SOURCES query_test.cc
  DEPS vggt_slam::pipeline vggt_slam::io nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(pipeline_stages_test SOURCES stages_test.cc
  DEPS vggt_slam::pipeline LABELS unit)
vggt_slam_add_test(pipeline_run_plan_test SOURCES run_plan_test.cc
  DEPS vggt_slam::pipeline nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(pipeline_batch_test SOURCES batch_test.cc
  DEPS vggt_slam::pipeline LABELS unit)
vggt_slam_add_test(pipeline_bounded_queue_test SOURCES bounded_queue_test.cc
  DEPS vggt_slam::pipeline LABELS unit)
vggt_slam_add_test(pipeline_keyframe_geometry_test
  SOURCES keyframe_geometry_test.cc
  DEPS vggt_slam::pipeline LABELS unit)
vggt_slam_add_test(pipeline_object_lifting_test SOURCES object_lifting_test.cc
  DEPS vggt_slam::pipeline vggt_slam::io opencv_imgcodecs LABELS unit)
vggt_slam_add_test(pipeline_detect_test SOURCES detect_test.cc
  DEPS vggt_slam::pipeline vggt_slam::io nlohmann_json::nlohmann_json LABELS unit)
vggt_slam_add_test(pipeline_sam3_segmenter_test SOURCES sam3_segmenter_test.cc
  DEPS vggt_slam::pipeline vggt_slam::io LABELS unit)
