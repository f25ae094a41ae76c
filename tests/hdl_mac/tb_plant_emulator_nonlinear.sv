// Icarus testbench of hdl/plant_emulator_nonlinear.sv (tests/hdl_mac/test_iverilog_emulator.py):
// STIMULUS holds, per update, 4 DAC words, 2 disturbance words, the noise flag and 4 excitation
// words (11 words); it
// loads SEED, runs UPDATES updates and prints "a k j WORD" (ADC word j after update k),
// "y k i WORD" (engine output i < 12 as the strobe gave it) and "c k CLOCKS".
`timescale 1ns / 1ps
module tb_plant_emulator_nonlinear #(
  parameter IMAGE_DIR = "",
  parameter TABLE_DIR = "",
  parameter STIMULUS = "",
  parameter int UPDATES = 1,
  parameter int SEED = 1,
  // the converters, delay and noise (emulator.json hdl_parameters)
  parameter int DELAY = 5, DAC_BITS = 16, DAC_SHIFT = 7, ADC_BITS = 12, ADC_SHIFT = 11,
  parameter int MEAS_SCALE = 3719579, PROC_SCALE = 9298948, PROCESS_HOLD = 10
);
  logic clk = 1'b0, rst_n = 1'b0, update = 1'b0, seed_load = 1'b0, noise_en = 1'b0;
  logic [95:0] dac = '0, excitation = '0;
  logic [47:0] disturbance = '0;
  logic [95:0] adc;
  logic busy, done, conflict, out_valid, var_ready;
  logic [15:0] clocks;
  logic [31:0] dac_clips, adc_clips, clamps, sats;
  logic [5:0] out_index;
  logic [23:0] out_word, var_rdata;
  logic [45:0] prog_rdata;
  logic [23:0] stim [11 * UPDATES];
  logic [23:0] y [64];

  plant_emulator_nonlinear #(.IMAGE_DIR(IMAGE_DIR), .TABLE_DIR(TABLE_DIR), .DELAY(DELAY), .DAC_BITS(DAC_BITS),
    .DAC_SHIFT(DAC_SHIFT), .ADC_BITS(ADC_BITS), .ADC_SHIFT(ADC_SHIFT), .MEAS_SCALE(MEAS_SCALE),
    .PROC_SCALE(PROC_SCALE), .PROCESS_HOLD(PROCESS_HOLD)) dut (
    .clk_i(clk), .rst_ni(rst_n), .update_i(update), .dac_i(dac), .excitation_i(excitation),
    .disturbance_i(disturbance),
    .noise_en_i(noise_en), .seed_load_i(seed_load), .seed_i(32'(SEED)), .adc_o(adc), .busy_o(busy),
    .done_o(done), .update_clocks_o(clocks), .dac_clip_count_o(dac_clips), .adc_clip_count_o(adc_clips),
    .table_clamp_count_o(clamps), .mac_saturation_count_o(sats), .conflict_o(conflict),
    .output_valid_o(out_valid), .output_index_o(out_index), .output_word_o(out_word),
    .var_ready_o(var_ready), .var_en_i(1'b0), .var_we_i(1'b0), .var_addr_i(8'd0), .var_wdata_i(24'd0),
    .var_rdata_o(var_rdata), .prog_en_i(1'b0), .prog_we_i(1'b0), .prog_lane_i(2'd0), .prog_addr_i(10'd0),
    .prog_wdata_i(46'd0), .prog_rdata_o(prog_rdata));

  always #5 clk = ~clk;
  always @(posedge clk) if (out_valid) y[out_index] <= out_word;

  initial begin
    $readmemh(STIMULUS, stim);
    repeat (2) @(posedge clk);
    rst_n <= 1'b1;
    @(posedge clk);
    seed_load <= 1'b1;
    @(posedge clk);
    seed_load <= 1'b0;
    for (int k = 0; k < UPDATES; k++) begin
      dac <= {stim[11*k+3], stim[11*k+2], stim[11*k+1], stim[11*k]};
      disturbance <= {stim[11*k+5], stim[11*k+4]};
      noise_en <= stim[11*k+6][0];
      excitation <= {stim[11*k+10], stim[11*k+9], stim[11*k+8], stim[11*k+7]};
      update <= 1'b1;
      @(posedge clk);
      update <= 1'b0;
      @(posedge clk);
      while (!done) @(posedge clk);
      @(posedge clk);
      for (int j = 0; j < 4; j++) $display("a %0d %0d %06h", k, j, adc[24*j +: 24]);
      for (int i = 0; i < 12; i++) $display("y %0d %0d %06h", k, i, y[i]);
      $display("c %0d %0d", k, clocks);
    end
    $finish;
  end
endmodule
