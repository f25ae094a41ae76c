// mac_engine: pipelined signed multiply-accumulate for discrete state-space models
// (section VI-B, Table IV): one MAC a clock per lane, running a sparse program from block RAM over
// a variable RAM, computing one update
//     y[k] = C x[k] + D u[k],   x[k+1] = A x[k] + B u[k]
// per start. Only the non-zero coefficients are in the program (gen/emit.py compiles it).
//
// Number formats (Table IV): variables 24-bit signed, coefficients 28-bit signed, both 22
// fractional bits. Products are exact (52 bits); the accumulator has 52 + log2(PROG_DEPTH) bits, so
// no row that fits the program RAM can overflow it: only write-back saturates. Write-back rounds
// half up, (sum + 2^21) >>> 22, then saturates to 24 bits and counts the saturation, exactly as
// host/golden/fixed_point.h (round_shift, saturate).
//
// ---- Instruction word (InstrBits = 28 + 2*(INDEX_BITS+1) + 2 = 46 bits for INDEX_BITS = 7) ----
//   [27:0]   coefficient   28-bit two's complement, 22 fractional bits
//   [35:28]  source        logical variable address of the multiplicand
//   [43:36]  destination   logical address the row's result goes to (read on the row's last term)
//   [44]     row_end       last term of a row: write the rounded, saturated sum to destination
//   [45]     stop          last instruction of this lane's program (it is still executed)
// A coefficient-0 instruction without row_end is a no-op (the compiler pads with it when two lanes
// would write back in the same clock, and an empty lane is a single no-op with stop). A lane also
// stops after the last address of its program RAM, so any image ends. A row left open by stop is
// discarded (never written). The .memh images hold one 46-bit word a line (12 hex digits).
//
// ---- Logical variable addresses (AddrBits = INDEX_BITS+1 = 8 bits) ----
//   0iiiiiii  state i (0..127): as a source x_i[k] (current bank), as a destination x_i[k+1]
//   10iiiiii  input i (0..63), written by the host before a start
//   11iiiiii  output i (0..63), written by output rows (a destination only)
// The variable RAM (4 * 2^INDEX_BITS = 512 words of 24 bits, one RAMB16) holds two state banks
// (ping-pong) and the io region: physical {2'b0b, i} = state i of bank b, {2'b10, io} = io word.
// x[k+1] goes to the other bank, so it never overwrites x[k] mid-update; the bank flips at the end
// of a run (the clock edge of its last write-back). The host's variable port sees x[k], the state
// the next run reads, i.e. the result of the last run.
//
// ---- Lanes ----
// LANES (1, 2, 4) lanes run in parallel from address 0 of their own program RAMs, each with its
// own copy of the variable RAM (read through port A). Write-backs of all lanes share port B of
// every copy: the compiler schedules the rows so that no two lanes write in the same clock (it pads
// with no-ops where they would). If a program breaks that rule, the lowest lane is written, the
// others are lost, and the sticky conflict_o is set: such a run is wrong and says so.
//
// ---- Timing ----
// start_i is taken at a clock edge E0 while idle (ignored while busy). Instruction n of a lane
// reads its operand at edge E(n+3), enters the accumulator at E(n+8) and is written back (if
// row_end) at edge E(n+11) (the nine stages of hdl/mac_lane.sv and the engine's write-back
// register; config/hardware.toml's operand_read_delay, accumulate_delay, write_back_delay);
// busy_o is high from E0 up to the edge of the last write-back (when done_o rises for one clock
// and the bank flips), or, when no lane's last instruction is a row_end, up to the last
// accumulate edge. A run whose longest lane has L instructions ending in a row_end therefore
// takes L + 10 clocks (kPipelineOverhead in the golden model, PIPELINE_OVERHEAD in gen/emit.py),
// counted in run_clocks_o. Output rows run first, and each output write is
// signalled (out_valid_o, out_index_o, out_word_o) in the clock after its edge, so a DAC can take
// y[k] long before x[k+1] is complete.
//
// ---- Host ports ----
// Variable port (var_*): one read/write port, registered read (1 clock), served only while idle
// (var_ready_o); while busy it belongs to the write-back and host accesses are ignored.
// Program port (prog_*): port B of the chosen lane's program RAM, served at any time;
// prog_rdata_o is registered. What it reaches depends on PROG_BANKS:
//   PROG_BANKS = 1  the one bank the engine runs from: a rewrite while running is used by this run
//                   if it lands before the fetch of that address (the plant emulator's model
//                   updates; hdl/dp_bram.sv on the collision)
//   PROG_BANKS = 2  double-buffered: every lane's program RAM holds an active bank, which the
//                   engine runs from, and a shadow bank, which the program port reads and writes
//                   (the same bank index in all lanes, prog_bank_o = the active one). A swap
//                   request (prog_swap_i, one clock) sets prog_swap_pending_o; the banks exchange
//                   at the first edge E where the request is pending (or arrives), the engine is
//                   idle and prog_swap_at_i is high: prog_bank_o flips, the pending flag clears and
//                   prog_swap_count_o counts it. Standalone, tie prog_swap_at_i = start_i: the swap
//                   happens at the start of the next run, which runs entirely on the new program;
//                   amb_controller drives its sample boundary. Requests while one is pending merge
//                   into it. A program-port write at the edge of the swap still goes to the old
//                   shadow, i.e. into the set that becomes active there; after the swap the shadow
//                   is the set that was active before. A run never sees a bank change: the swap
//                   needs the engine idle, and fetches read only the active bank.
module mac_engine #(
  parameter int LANES = 1,
  parameter int PROG_DEPTH = amb_pkg::PlantProgramDepth,      // words of one program bank
  parameter int PROG_BANKS = 1,         // 1, or 2: active + shadow bank (see Host ports)
  parameter int INDEX_BITS = amb_pkg::IndexBits,
  // Program images: "" = all zero; else lane n loads {PROG_INIT_PREFIX, "<n>.memh"} (into bank 0,
  // the active bank after reset).
  parameter PROG_INIT_PREFIX = "",
  localparam int CoefBits = amb_pkg::CoefficientBits,
  localparam int VarBits = amb_pkg::VariableBits,
  localparam int AddrBits = INDEX_BITS + 1,
  localparam int InstrBits = CoefBits + 2 * AddrBits + 2,
  localparam int PcBits = $clog2(PROG_DEPTH),
  localparam int LaneBits = (LANES > 1) ? $clog2(LANES) : 1,
  localparam int ClockBits = 16
) (
  input  logic                  clk_i,
  input  logic                  rst_ni,
  // run control
  input  logic                  start_i,
  output logic                  busy_o,
  output logic                  done_o,              // one clock, after the last write-back
  output logic [ClockBits-1:0]  run_clocks_o,        // clocks of the last completed run
  output logic [31:0]           saturation_count_o,  // saturated write-backs since reset (wraps)
  output logic                  conflict_o,          // sticky: two lanes wrote in one clock
  output logic                  bank_o,              // bank holding x[k]
  // output write strobe (one clock per output row written)
  output logic                  out_valid_o,
  output logic [INDEX_BITS-2:0] out_index_o,
  output logic [VarBits-1:0]    out_word_o,
  // host variable port (idle only)
  output logic                  var_ready_o,
  input  logic                  var_en_i,
  input  logic                  var_we_i,
  input  logic [AddrBits-1:0]   var_addr_i,          // logical address
  input  logic [VarBits-1:0]    var_wdata_i,
  output logic [VarBits-1:0]    var_rdata_o,
  // host program port (any time)
  input  logic                  prog_en_i,
  input  logic                  prog_we_i,
  input  logic [LaneBits-1:0]   prog_lane_i,
  input  logic [PcBits-1:0]     prog_addr_i,
  input  logic [InstrBits-1:0]  prog_wdata_i,
  output logic [InstrBits-1:0]  prog_rdata_o,
  // program banks (PROG_BANKS = 2; with one bank: inputs unused, outputs 0)
  input  logic                  prog_swap_i,         // request: exchange active and shadow bank
  input  logic                  prog_swap_at_i,      // a pending swap may happen at this edge
  output logic                  prog_bank_o,         // active bank (the engine runs from it)
  output logic                  prog_swap_pending_o, // a request waits for its edge
  output logic [31:0]           prog_swap_count_o    // swaps since reset (wraps)
);

  localparam int VarAddrBits = INDEX_BITS + 2;

  logic                  bank_q;
  logic [LANES-1:0]      lane_active, lane_active_next;
  logic [LANES-1:0]      lane_wb_valid, lane_wb_saturated;
  logic [AddrBits-1:0]   lane_wb_dest [LANES];
  logic [VarBits-1:0]    lane_wb_word [LANES];
  logic [VarBits-1:0]    lane_var_rdata [LANES];
  logic [InstrBits-1:0]  lane_prog_rdata [LANES];
  logic                  busy, busy_q, start, run_end;

  // busy = |lane_active, kept in a register of its own (loaded from the lanes' active_next_o, which
  // is active_o after the coming edge): the port-B select of every lane's variable RAM and the
  // start logic start at one flip-flop, not behind an OR of forty lane registers spread over the
  // chip (the 4-lane tops' critical path).
  // A write-back request of the lanes (stage 9) keeps the engine busy for its write (stage 10).
  logic busy_d;
  assign busy    = busy_q;
  assign busy_d  = (|lane_active_next) | (|lane_wb_valid);
  assign start   = start_i & ~busy;
  assign run_end = busy & ~busy_d;

  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      busy_q <= 1'b0;
    end else begin
      busy_q <= busy_d;
    end
  end

  // The register and the OR it stands for never differ: a lane's active_next_o is its active_o
  // after the coming edge by construction (hdl/mac_lane.sv), and the bit-exact suites would see a
  // difference as a start, a write-back or a run's clock count that moves. (A run-time $error
  // comparing them made the plant emulator's lock-step test, two models in one process, hang in
  // a model's destructor under Verilator 5.006.) The lanes' active_o is then read by nothing.
  logic unused_lane_active;
  assign unused_lane_active = ^lane_active;
  //

  // ---- write-back: the lowest lane with a result wins (the compiler never makes two) --------
  logic                  wb_valid, wb_saturated, wb_conflict;
  logic [AddrBits-1:0]   wb_dest;
  logic [VarBits-1:0]    wb_word;

  always_comb begin
    wb_valid     = 1'b0;
    wb_saturated = 1'b0;
    wb_dest      = '0;
    wb_word      = '0;
    for (int l = LANES - 1; l >= 0; l--) begin
      if (lane_wb_valid[l]) begin
        wb_valid     = 1'b1;
        wb_saturated = lane_wb_saturated[l];
        wb_dest      = lane_wb_dest[l];
        wb_word      = lane_wb_word[l];
      end
    end
  end

  if (LANES > 1) begin : g_conflict
    // more than one bit set: x & (x - 1) clears the lowest one
    assign wb_conflict = |(lane_wb_valid & (lane_wb_valid - 1'b1));
  end else begin : g_no_conflict
    assign wb_conflict = 1'b0;
  end

  // ---- stage 10: the chosen write-back in the engine's registers, written into every copy of
  // the variable RAM at the next edge. The word reaches the RAMs of all lanes, which the placer
  // spreads over the chip; with this register the lanes' multiplexer and that route each have a
  // clock (without it, the route from one lane's stage 9 through the multiplexer into the other
  // lanes' RAMs was the worst path of the 4-lane tops and of hil_top, 7.5-9.5 ns of it route).
  // Each lane's RAM has its own copy of the register (keep: synthesis would merge the copies,
  // which have the same inputs, into one whose outputs must reach every RAM), so each copy can sit
  // beside its RAM; the output stream takes its own copy.
  logic [VarAddrBits-1:0] wb_addr, host_addr;
  logic                   wb_valid_q;
  logic [AddrBits-1:0]    wb_dest_q;
  logic [VarBits-1:0]     wb_word_q;
  logic [LANES-1:0]       var_b_en, var_b_we;
  logic [VarAddrBits-1:0] var_b_addr [LANES];
  logic [VarBits-1:0]     var_b_wdata [LANES];

  // x[k+1] goes to the other bank; the host sees the current one (x[k]). The bank flips at the
  // edge of the last write, after its address was taken.
  assign wb_addr   = wb_dest[AddrBits-1] ? {2'b10, wb_dest[INDEX_BITS-1:0]}
                                         : {1'b0, ~bank_q, wb_dest[INDEX_BITS-1:0]};
  assign host_addr = var_addr_i[AddrBits-1] ? {2'b10, var_addr_i[INDEX_BITS-1:0]}
                                            : {1'b0, bank_q, var_addr_i[INDEX_BITS-1:0]};

  for (genvar l = 0; l < LANES; l++) begin : g_write
    logic                   valid_q;
    logic [VarAddrBits-1:0] addr_q;
    logic [VarBits-1:0]     word_q;
    (* keep *) always_ff @(posedge clk_i or negedge rst_ni) begin
      if (!rst_ni) begin
        valid_q <= 1'b0;
      end else begin
        valid_q <= busy & wb_valid;
      end
    end
    (* keep *) always_ff @(posedge clk_i) begin
      if (wb_valid) begin
        addr_q <= wb_addr;
        word_q <= wb_word;
      end
    end
    // port B of this lane's RAM: the write-back while busy, the host while idle. valid_q implies
    // busy (busy covers the write's clock), and while busy without a write the port is off, so
    // address and data are chosen by the local valid_q, not by the one busy register of the engine
    // (whose route to every RAM became the worst path once the write registers were per lane).
    assign var_b_en[l]    = valid_q | (~busy & var_en_i);
    assign var_b_we[l]    = valid_q | (~busy & var_we_i);
    assign var_b_addr[l]  = valid_q ? addr_q : host_addr;
    assign var_b_wdata[l] = valid_q ? word_q : var_wdata_i;
  end

  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      wb_valid_q <= 1'b0;
    end else begin
      wb_valid_q <= busy & wb_valid;
    end
  end

  always_ff @(posedge clk_i) begin
    if (wb_valid) begin
      wb_dest_q <= wb_dest;
      wb_word_q <= wb_word;
    end
  end

  assign var_ready_o = ~busy;
  assign var_rdata_o = lane_var_rdata[0];

  // ---- program banks -------------------------------------------------------------------------
  logic        prog_bank_q;
  logic        swap_pending_q;
  logic [31:0] swap_count_q;

  if (PROG_BANKS == 2) begin : g_banks
    logic swap_pending_d, swap_now;
    assign swap_pending_d = swap_pending_q | prog_swap_i;
    assign swap_now       = swap_pending_d & ~busy & prog_swap_at_i;
    always_ff @(posedge clk_i or negedge rst_ni) begin
      if (!rst_ni) begin
        prog_bank_q    <= 1'b0;
        swap_pending_q <= 1'b0;
        swap_count_q   <= '0;
      end else begin
        swap_pending_q <= swap_pending_d & ~swap_now;
        if (swap_now) begin
          prog_bank_q  <= ~prog_bank_q;
          swap_count_q <= swap_count_q + 1'b1;
        end
      end
    end
  end else begin : g_one_bank
    logic unused_swap;
    assign unused_swap    = prog_swap_i ^ prog_swap_at_i;
    assign prog_bank_q    = 1'b0;
    assign swap_pending_q = 1'b0;
    assign swap_count_q   = '0;
  end

  // ---- lanes ---------------------------------------------------------------------------------
  for (genvar l = 0; l < LANES; l++) begin : g_lane
    localparam logic [7:0] Digit = 8'(48 + l);   // ASCII '0' + l
    mac_lane #(
      .PROG_DEPTH     (PROG_DEPTH),
      .PROG_BANKS     (PROG_BANKS),
      .INDEX_BITS     (INDEX_BITS),
      .PROG_INIT_FILE ((PROG_INIT_PREFIX == "") ? "" : {PROG_INIT_PREFIX, Digit, ".memh"})
    ) u_lane (
      .clk_i          (clk_i),
      .rst_ni         (rst_ni),
      .start_i        (start),
      .bank_i         (bank_q),
      .prog_bank_i    (prog_bank_q),
      .active_o       (lane_active[l]),
      .active_next_o  (lane_active_next[l]),
      .wb_valid_o     (lane_wb_valid[l]),
      .wb_dest_o      (lane_wb_dest[l]),
      .wb_word_o      (lane_wb_word[l]),
      .wb_saturated_o (lane_wb_saturated[l]),
      .var_en_i       (var_b_en[l]),
      .var_we_i       (var_b_we[l]),
      .var_addr_i     (var_b_addr[l]),
      .var_wdata_i    (var_b_wdata[l]),
      .var_rdata_o    (lane_var_rdata[l]),
      .prog_en_i      (prog_en_i && (LANES == 1 || prog_lane_i == LaneBits'(l))),
      .prog_we_i      (prog_we_i),
      .prog_addr_i    (prog_addr_i),
      .prog_wdata_i   (prog_wdata_i),
      .prog_rdata_o   (lane_prog_rdata[l])
    );
  end

  if (LANES > 1) begin : g_prog_mux
    logic [LaneBits-1:0] prog_lane_q;   // lane of the read in flight
    always_ff @(posedge clk_i or negedge rst_ni) begin
      if (!rst_ni) begin
        prog_lane_q <= '0;
      end else if (prog_en_i) begin
        prog_lane_q <= prog_lane_i;
      end
    end
    assign prog_rdata_o = lane_prog_rdata[prog_lane_q];
  end else begin : g_prog_single
    assign prog_rdata_o = lane_prog_rdata[0];
  end

  // ---- counters and status -------------------------------------------------------------------
  logic [ClockBits-1:0] clock_q, run_clocks_q;
  logic [31:0]          saturation_count_q;
  logic                 done_q, conflict_q;
  logic                 out_valid_q;
  logic [INDEX_BITS-2:0] out_index_q;
  logic [VarBits-1:0]   out_word_q;

  always_ff @(posedge clk_i or negedge rst_ni) begin
    if (!rst_ni) begin
      bank_q             <= 1'b0;
      clock_q            <= '0;
      run_clocks_q       <= '0;
      saturation_count_q <= '0;
      done_q             <= 1'b0;
      conflict_q         <= 1'b0;
      out_valid_q        <= 1'b0;
    end else begin
      done_q      <= run_end;
      out_valid_q <= busy & wb_valid_q & wb_dest_q[AddrBits-1] & wb_dest_q[AddrBits-2];
      if (start) begin
        clock_q <= '0;
      end else if (busy) begin
        clock_q <= clock_q + 1'b1;
      end
      if (run_end) begin
        bank_q       <= ~bank_q;
        run_clocks_q <= clock_q + 1'b1;
      end
      if (busy & wb_saturated) begin
        saturation_count_q <= saturation_count_q + 1'b1;
      end
      if (busy & wb_conflict) begin
        conflict_q <= 1'b1;
      end
    end
  end

  always_ff @(posedge clk_i) begin
    out_index_q <= wb_dest_q[INDEX_BITS-2:0];
    out_word_q  <= wb_word_q;
  end

  assign busy_o             = busy;
  assign done_o             = done_q;
  assign run_clocks_o       = run_clocks_q;
  assign saturation_count_o = saturation_count_q;
  assign conflict_o         = conflict_q;
  assign bank_o             = bank_q;
  assign out_valid_o        = out_valid_q;
  assign out_index_o        = out_index_q;
  assign out_word_o         = out_word_q;
  assign prog_bank_o        = prog_bank_q;
  assign prog_swap_pending_o = swap_pending_q;
  assign prog_swap_count_o  = swap_count_q;

endmodule
