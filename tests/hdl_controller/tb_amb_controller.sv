// tb_amb_controller: amb_controller under Icarus, sample by sample against the golden controller
// (tests/hdl_controller/iverilog_controller_sim.py compares). The program image is bank 0 from
// PROG_PREFIX (the engine appends "<lane>.memh"); the states start at zero (dp_bram's zero fill),
// as the golden model's clear_states(). STIMULUS ($readmemh, one sample a line:
// {compensation, ref[3..0], adc[3..0]}) is presented before each tick; the idle clocks between
// samples are jumped with skip_i (amb_sample_timer: equivalent to single clocks), as the Verilated
// wrapper's advance_fast does. Written to RESULTS, with edges counted as the wrapper counts them
// (an edge with a jump of s counts 1 + s):
//   d k offset channel word   a DAC write of sample k, offset = edge - tick edge of sample k
//   s k compute adc_to_dac mac   the counters of sample k, read when sample_done_o is high
//   c samples overruns mac_sat interp_sat clamps missing conflict swaps   the counters at the end
// Program swap (SWAP_PREFIX != ""): the non-zero words of that image go into the shadow bank
// through the program port, one an evaluated edge from the first tick on (while samples run), and
// prog_swap_i is pulsed for one clock SWAP_OFFSET clocks after the tick of sample SWAP_SAMPLE: by
// default in its input load, where the engine is idle but the sample is not over, so the banks
// must wait for that sample's end edge (the engine alone would let them exchange there). A second
// pulse in sample SWAP_BACK_SAMPLE (-1: none) brings the first set back.
// Tables: +interp_bilinear_dir= / +interp_quadratic_dir=.
`timescale 1ns / 1ps
module tb_amb_controller #(
  parameter int LANES = 1,
  parameter int INTERP_QUADRATIC = 0,
  parameter PROG_PREFIX = "prog_lane",
  parameter STIMULUS = "stimulus.memh",
  parameter RESULTS = "results.txt",
  parameter int N_SAMPLES = 1,
  parameter SWAP_PREFIX = "",
  parameter int SWAP_SAMPLE = -1,
  parameter int SWAP_BACK_SAMPLE = -1,
  parameter int SWAP_OFFSET = 3
);
  localparam int ProgDepth = amb_pkg::ControllerProgramDepth / LANES;  // the lanes share a bank's words
  localparam int PcBits = $clog2(ProgDepth);
  localparam int Axes = amb_pkg::Axes;
  localparam int VarBits = amb_pkg::VariableBits;
  localparam int SampleClocks = amb_pkg::SampleClocks;
  localparam int TimerBits = $clog2(SampleClocks + 1);
  localparam int LaneBits = (LANES > 1) ? $clog2(LANES) : 1;

  logic clk = 1'b0;
  logic rst_n = 1'b0;
  logic enable = 1'b0;
  logic compensation = 1'b0;
  logic [Axes*VarBits-1:0] adc = '0, x_ref = '0;
  logic [Axes*VarBits-1:0] dac;
  logic [Axes-1:0] dac_strobe;
  logic skip = 1'b0;
  logic [TimerBits-1:0] skip_clocks = '0;
  logic [2*Axes*VarBits:0] stimulus [N_SAMPLES];
  logic [45:0] swap_image [LANES*ProgDepth];
  logic prog_en = 1'b0, prog_we = 1'b0, prog_swap = 1'b0;
  logic [LaneBits-1:0] prog_lane = '0;
  logic [PcBits-1:0] prog_addr = '0;
  logic [45:0] prog_wdata = '0;
  int swap_next = 0;   // next image word to write
  int swaps_sent = 0;

  logic        sample_done, conflict, quiescent, var_ready, prog_bank, swap_pending;
  logic [15:0] compute_clocks, adc_to_dac_clocks, mac_clocks;
  logic [31:0] sample_count, overrun_count, mac_saturation_count, interp_saturation_count;
  logic [31:0] interp_clamp_count, dac_missing_count, swap_count;
  logic [TimerBits-1:0] skippable, sample_timer;
  logic [23:0] var_rdata;
  logic [45:0] prog_rdata;

  amb_controller #(
    .LANES            (LANES),
    .PROG_DEPTH       (ProgDepth),
    .PROG_INIT_PREFIX (PROG_PREFIX),
    .SAMPLE_CLOCKS    (SampleClocks),
    .INTERP_QUADRATIC (INTERP_QUADRATIC)
  ) u_dut (
    .clk_i                     (clk),
    .rst_ni                    (rst_n),
    .enable_i                  (enable),
    .compensation_i            (compensation),
    .adc_i                     (adc),
    .x_ref_i                   (x_ref),
    .dac_o                     (dac),
    .dac_strobe_o              (dac_strobe),
    .sample_done_o             (sample_done),
    .compute_clocks_o          (compute_clocks),
    .adc_to_dac_clocks_o       (adc_to_dac_clocks),
    .mac_clocks_o              (mac_clocks),
    .sample_count_o            (sample_count),
    .overrun_count_o           (overrun_count),
    .mac_saturation_count_o    (mac_saturation_count),
    .interp_saturation_count_o (interp_saturation_count),
    .interp_clamp_count_o      (interp_clamp_count),
    .dac_missing_count_o       (dac_missing_count),
    .conflict_o                (conflict),
    .quiescent_o               (quiescent),
    .skip_i                    (skip),
    .skip_clocks_i             (skip_clocks),
    .skippable_o               (skippable),
    .sample_timer_o            (sample_timer),
    .var_ready_o               (var_ready),
    .var_en_i                  (1'b0),
    .var_we_i                  (1'b0),
    .var_addr_i                (8'd0),
    .var_wdata_i               (24'd0),
    .var_rdata_o               (var_rdata),
    .prog_en_i                 (prog_en),
    .prog_we_i                 (prog_we),
    .prog_lane_i               (prog_lane),
    .prog_addr_i               (prog_addr),
    .prog_wdata_i              (prog_wdata),
    .prog_rdata_o              (prog_rdata),
    .prog_swap_i               (prog_swap),
    .prog_bank_o               (prog_bank),
    .prog_swap_pending_o       (swap_pending),
    .prog_swap_count_o         (swap_count)
  );

  always #5 clk <= ~clk;

  longint edge_count = 0, last_tick = 0, prior_tick = 0, jump = 0, evaluated = 0;
  int fd, started = 0, done = 0, k_dac, k_done;
  logic [31:0] samples_seen = '0;
  logic stuck = 1'b0;

  task automatic present(input int k);
    {compensation, x_ref, adc} = stimulus[k];
  endtask

  initial begin
    $readmemh(STIMULUS, stimulus);
    if (SWAP_PREFIX != "") begin
      for (int l = 0; l < LANES; l++) begin
        $readmemh($sformatf("%s%0d.memh", SWAP_PREFIX, l), swap_image, l * ProgDepth, (l + 1) * ProgDepth - 1);
      end
    end else begin
      swap_next = LANES * ProgDepth;
    end
    fd = $fopen(RESULTS, "w");
    if (fd == 0) begin
      $display("tb_amb_controller: cannot write %s", RESULTS);
      $finish;
    end
    // reset over two edges, as the wrapper's reset()
    @(posedge clk);
    #1 rst_n = 1'b1;
    @(posedge clk);
    #1;
    present(0);
    enable = 1'b1;   // the next edge is the first tick
    while (done < N_SAMPLES && !stuck) begin
      // jump the idle clocks up to the next tick
      jump = 0;
      if (quiescent && skippable > 0) begin
        jump = skippable;
        skip = 1'b1;
        skip_clocks = skippable;
      end
      // the shadow image, one non-zero word an edge, once the samples run
      prog_en = 1'b0;
      prog_we = 1'b0;
      while (started > 0 && swap_next < LANES * ProgDepth && swap_image[swap_next] == '0) swap_next++;
      if (started > 0 && swap_next < LANES * ProgDepth) begin
        prog_en = 1'b1;
        prog_we = 1'b1;
        prog_lane = LaneBits'(swap_next / ProgDepth);
        prog_addr = PcBits'(swap_next % ProgDepth);
        prog_wdata = swap_image[swap_next];
        swap_next++;
      end
      // the swap request, in the work of sample SWAP_SAMPLE
      prog_swap = SWAP_PREFIX != "" && ((swaps_sent == 0 && started == SWAP_SAMPLE + 1) ||
                                        (swaps_sent == 1 && started == SWAP_BACK_SAMPLE + 1)) &&
                  edge_count + 1 - last_tick == SWAP_OFFSET;
      if (prog_swap) begin
        swaps_sent++;
        if (swap_next < LANES * ProgDepth) begin
          $display("tb_amb_controller: the swap at sample %0d comes before the shadow image is written", SWAP_SAMPLE);
          stuck = 1'b1;
        end
      end
      @(posedge clk);
      edge_count += 1 + jump;
      evaluated++;
      #1;
      skip = 1'b0;
      skip_clocks = '0;
      prog_swap = 1'b0;
      if (sample_count != samples_seen) begin
        samples_seen = sample_count;
        prior_tick = last_tick;
        last_tick = edge_count;
        started++;
        if (started < N_SAMPLES) present(started);   // latched at the next tick
      end
      // a DAC write registered at a tick edge belongs to the sample before it
      k_dac = (last_tick == edge_count) ? started - 2 : started - 1;
      for (int j = 0; j < Axes; j++) begin
        if (dac_strobe[j]) begin
          $fdisplay(fd, "d %0d %0d %0d %0d", k_dac,
                    edge_count - ((last_tick == edge_count) ? prior_tick : last_tick), j,
                    $signed(dac[j*VarBits +: VarBits]));
        end
      end
      if (sample_done) begin
        k_done = (last_tick + 1 >= edge_count) ? started - 2 : started - 1;
        $fdisplay(fd, "s %0d %0d %0d %0d", k_done, compute_clocks, adc_to_dac_clocks, mac_clocks);
        done++;
      end
      if (edge_count > longint'(N_SAMPLES + 2) * SampleClocks) begin
        $display("tb_amb_controller: %0d samples done after %0d clocks", done, edge_count);
        stuck = 1'b1;
      end
    end
    $fdisplay(fd, "c %0d %0d %0d %0d %0d %0d %0d %0d", sample_count, overrun_count, mac_saturation_count,
              interp_saturation_count, interp_clamp_count, dac_missing_count, conflict, swap_count);
    $fclose(fd);
    $display("tb_amb_controller: %0d samples, %0d clocks (%0d evaluated)", done, edge_count, evaluated);
    $finish;
  end
endmodule
